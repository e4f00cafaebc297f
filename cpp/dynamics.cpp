// Pinocchio's algorithms (header-only) for the compiled closed loop.
#include "dynamics.hpp"

#include <cmath>
#include <stdexcept>

#include "pinocchio/algorithm/aba.hpp"
#include "pinocchio/algorithm/jacobian.hpp"
#include "pinocchio/algorithm/kinematics.hpp"
#include "pinocchio/algorithm/regressor.hpp"
#include "pinocchio/algorithm/rnea.hpp"
#include "pinocchio/multibody.hpp"
#include "pinocchio/spatial.hpp"

namespace payload_native {

namespace pin = pinocchio;

// The joints the loop builds (revolute and prismatic, aligned or not, nq == nv), in a joint
// collection of their own: Pinocchio's default one has 25 joint types (free flyer,
// spherical, composite, mimic, ...), and every algorithm is compiled for every one of them
// (in the default collection this file took 140 s of CPU and 4 GB to compile).
template <typename S, int O>
struct LoopJointsTpl {
  typedef S Scalar;
  static constexpr int Options = O;
  typedef boost::variant<pin::JointModelRevoluteTpl<S, O, 0>, pin::JointModelRevoluteTpl<S, O, 1>,
                         pin::JointModelRevoluteTpl<S, O, 2>,
                         pin::JointModelRevoluteUnalignedTpl<S, O>,
                         pin::JointModelPrismaticTpl<S, O, 0>, pin::JointModelPrismaticTpl<S, O, 1>,
                         pin::JointModelPrismaticTpl<S, O, 2>,
                         pin::JointModelPrismaticUnalignedTpl<S, O>>
      JointModelVariant;
  typedef boost::variant<pin::JointDataRevoluteTpl<S, O, 0>, pin::JointDataRevoluteTpl<S, O, 1>,
                         pin::JointDataRevoluteTpl<S, O, 2>,
                         pin::JointDataRevoluteUnalignedTpl<S, O>,
                         pin::JointDataPrismaticTpl<S, O, 0>, pin::JointDataPrismaticTpl<S, O, 1>,
                         pin::JointDataPrismaticTpl<S, O, 2>,
                         pin::JointDataPrismaticUnalignedTpl<S, O>>
      JointDataVariant;
};

using Model = pin::ModelTpl<double, 0, LoopJointsTpl>;
using Data = pin::DataTpl<double, 0, LoopJointsTpl>;
using JointModel = pin::JointModelTpl<double, 0, LoopJointsTpl>;
using Vec = Eigen::Ref<const Eigen::VectorXd>;

struct Dynamics::Impl {
  Model model;  // the plant: the arm with the payload of the run
  Data data;
  int payload_joint = 0;
  pin::Inertia nominal;
  Eigen::VectorXd zero;
  RowMatrix regressor;
  // the arm's own model, shared by the copies (read only); its Data made by a copy when it
  // first needs it
  std::shared_ptr<const Model> bare;
  std::unique_ptr<Data> bare_data;
  pin::Inertia unit;  // the 1 kg payload in the payload joint's frame
  Eigen::VectorXd phi;
  std::vector<pin::Motion> w_of;  // bilinear_terms: each body's velocity from w
  // the arm's own model with some mass of the payload (gravity_with), made when first needed
  std::unique_ptr<Model> with;
  std::unique_ptr<Data> with_data;

  // the arm's own model's Data (made when first needed)
  Data& bare_pass() {
    if (!bare_data) {
      bare_data = std::make_unique<Data>(*bare);
      phi = Eigen::VectorXd::Zero(bare->nv);
    }
    return *bare_data;
  }

  // The plant's ABA first pass (Pinocchio's AbaLocalConventionForwardStep1: each joint's
  // placement, the bodies' velocities, their momenta I v, the bias forces) and the (q, v) it
  // was made at. Slotine-Li's recursion at the state (bilinear_terms) takes its kinematics
  // from it, and the ABA at the same (q, v) just after (the loop's next step) does not make
  // it again: `fresh` until that ABA's backward pass changes its inertias and forces.
  Eigen::VectorXd at_q, at_v;
  bool kinematics = false, fresh = false;
  std::unique_ptr<Data> reference_data;  // aba_reference's

  bool prepared(const Vec& q, const Vec& v) const {
    return kinematics && at_q == q && at_v == v;
  }
  void prepare(const Vec& q, const Vec& v);
  void forget() { kinematics = fresh = false; }
  void bilinear_pass(const Vec& q, const Vec& v, const Vec& w, const Vec& a,
                     Eigen::Ref<Eigen::VectorXd> kappa);

  // RNEA's backward pass of one force ``f`` on the payload joint's body alone, on the joint
  // placements of the pass `kin` just made: the joints' share of it, into ``phi``
  void payload_share(pin::Force f, Data& kin);
};

static JointModel joint_model(const JointSpec& spec) {
  const std::string& t = spec.type;
  if (t == "JointModelRX") return pin::JointModelRX();
  if (t == "JointModelRY") return pin::JointModelRY();
  if (t == "JointModelRZ") return pin::JointModelRZ();
  if (t == "JointModelPX") return pin::JointModelPX();
  if (t == "JointModelPY") return pin::JointModelPY();
  if (t == "JointModelPZ") return pin::JointModelPZ();
  if (t == "JointModelRevoluteUnaligned") return pin::JointModelRevoluteUnaligned(spec.axis);
  if (t == "JointModelPrismaticUnaligned") return pin::JointModelPrismaticUnaligned(spec.axis);
  throw std::invalid_argument("joint type " + t +
                              " is not built by the compiled loop (revolute and prismatic "
                              "joints are: JointModelR*, JointModelP*, *Unaligned)");
}

Dynamics::Dynamics(const std::vector<JointSpec>& joints, const Eigen::VectorXd& armature,
                   const Eigen::Vector3d& gravity, int payload_joint, const JointSpec& unit)
    : impl_(new Impl) {
  Model& model = impl_->model;
  for (std::size_t i = 0; i < joints.size(); ++i) {
    const JointSpec& j = joints[i];
    if (j.parent < 0 || j.parent > static_cast<int>(i))
      throw std::invalid_argument("joint " + std::to_string(i + 1) + " has parent " +
                                  std::to_string(j.parent) + ", not an earlier joint");
    pin::SE3 placement(j.rotation, j.translation);
    const auto id = model.addJoint(static_cast<pin::JointIndex>(j.parent), joint_model(j),
                                   placement, "joint_" + std::to_string(i + 1));
    model.inertias[id] = pin::Inertia(j.mass, j.lever, pin::Symmetric3(j.inertia));
  }
  if (armature.size() != model.nv)
    throw std::invalid_argument("armature has " + std::to_string(armature.size()) +
                                " entries, the model " + std::to_string(model.nv));
  if (model.nq != model.nv) throw std::invalid_argument("only joints with nq == nv are built");
  model.armature = armature;
  model.gravity = pin::Motion(gravity, Eigen::Vector3d::Zero());
  if (payload_joint < 1 || payload_joint >= model.njoints)
    throw std::invalid_argument("payload joint " + std::to_string(payload_joint) +
                                " is not a joint of the model");
  impl_->payload_joint = payload_joint;
  impl_->nominal = model.inertias[payload_joint];
  impl_->data = Data(model);
  impl_->zero = Eigen::VectorXd::Zero(model.nv);
  impl_->bare = std::make_shared<const Model>(model);
  impl_->unit = pin::Inertia(unit.mass, unit.lever, pin::Symmetric3(unit.inertia));
}

Dynamics::~Dynamics() = default;

Dynamics::Dynamics(const Dynamics& other) : impl_(new Impl) {
  impl_->model = other.impl_->model;
  impl_->data = Data(impl_->model);
  impl_->payload_joint = other.impl_->payload_joint;
  impl_->nominal = other.impl_->nominal;
  impl_->zero = other.impl_->zero;
  impl_->bare = other.impl_->bare;
  impl_->unit = other.impl_->unit;
}

int Dynamics::nv() const { return impl_->model.nv; }
int Dynamics::njoints() const { return impl_->model.njoints; }

void Dynamics::set_payload_inertia(double mass, const Eigen::Vector3d& lever,
                                   const Eigen::Matrix3d& inertia) {
  impl_->model.inertias[impl_->payload_joint] =
      pin::Inertia(mass, lever, pin::Symmetric3(inertia));
  impl_->forget();  // the first pass has the payload's body's old inertia
}

void Dynamics::Impl::prepare(const Vec& q, const Vec& v) {
  using Pass1 = pin::impl::AbaLocalConventionForwardStep1<double, 0, LoopJointsTpl, Vec, Vec>;
  data.v[0].setZero();
  data.a_gf[0] = -model.gravity;
  data.f[0].setZero();
  for (pin::JointIndex i = 1; i < static_cast<pin::JointIndex>(model.njoints); ++i)
    Pass1::run(model.joints[i], data.joints[i], Pass1::ArgsType(model, data, q, v));
  at_q = q;
  at_v = v;
  kinematics = fresh = true;
}

// ABA's last pass (Pinocchio's AbaLocalConventionForwardStep2) for the accelerations alone:
// without the bodies' accelerations and forces it computes after them, which nothing reads.
struct AbaAcceleration : pin::fusion::JointUnaryVisitorBase<AbaAcceleration> {
  typedef boost::fusion::vector<const Model&, Data&> ArgsType;

  template <typename JointModel>
  static void algo(const pin::JointModelBase<JointModel>& jmodel,
                   pin::JointDataBase<typename JointModel::JointDataDerived>& jdata,
                   const Model& model, Data& data) {
    const pin::JointIndex i = jmodel.id();
    data.a_gf[i] += data.liMi[i].actInv(data.a_gf[model.parents[i]]);
    jmodel.jointVelocitySelector(data.ddq).noalias() =
        jdata.Dinv() * jmodel.jointVelocitySelector(data.u) -
        jdata.UDinv().transpose() * data.a_gf[i].toVector();
    data.a_gf[i] += jdata.S() * jmodel.jointVelocitySelector(data.ddq);
  }
};

// Pinocchio's ABA (abaLocalConvention, what pin::aba runs) in its three passes, the first
// one shared with Slotine-Li's recursion at the same (q, v) (Impl::prepare): the same
// accelerations to the bit.
void Dynamics::aba(const Vec& q, const Vec& v, const Vec& tau, Eigen::Ref<Eigen::VectorXd> a) {
  Impl& d = *impl_;
  const Model& model = d.model;
  Data& data = d.data;
  if (!(d.fresh && d.prepared(q, v))) d.prepare(q, v);
  d.fresh = false;
  data.u = tau;
  using Pass2 = pin::impl::AbaLocalConventionBackwardStep<double, 0, LoopJointsTpl>;
  for (pin::JointIndex i = static_cast<pin::JointIndex>(model.njoints) - 1; i > 0; --i)
    Pass2::run(model.joints[i], data.joints[i], Pass2::ArgsType(model, data));
  for (pin::JointIndex i = 1; i < static_cast<pin::JointIndex>(model.njoints); ++i)
    AbaAcceleration::run(model.joints[i], data.joints[i], AbaAcceleration::ArgsType(model, data));
  a = data.ddq;
}

void Dynamics::aba_reference(const Vec& q, const Vec& v, const Vec& tau,
                             Eigen::Ref<Eigen::VectorXd> a) {
  Impl& d = *impl_;
  if (!d.reference_data) d.reference_data = std::make_unique<Data>(d.model);
  a = pin::aba(d.model, *d.reference_data, q, v, tau);
}

void Dynamics::forget() { impl_->forget(); }

const RowMatrix& Dynamics::gravity_regressor(const Eigen::Ref<const Eigen::VectorXd>& q) {
  // through regressor(): one instantiation of Pinocchio's regressor for Eigen::Ref arguments
  return regressor(q, impl_->zero, impl_->zero);
}

// RNEA's backward step for one force: the joint's share S^T f of it.
struct ForceStep : pin::fusion::JointUnaryVisitorBase<ForceStep> {
  typedef boost::fusion::vector<const pin::Force&, Eigen::VectorXd&> ArgsType;

  template <typename JointModel>
  static void algo(const pin::JointModelBase<JointModel>& jmodel,
                   pin::JointDataBase<typename JointModel::JointDataDerived>& jdata,
                   const pin::Force& f, Eigen::VectorXd& out) {
    jmodel.jointVelocitySelector(out) = jdata.S().transpose() * f;
  }
};

void Dynamics::gravity_terms(const Eigen::Ref<const Eigen::VectorXd>& q,
                             Eigen::Ref<Eigen::VectorXd> g0, Eigen::Ref<Eigen::VectorXd> phi) {
  Impl& d = *impl_;
  Data& data = d.bare_pass();
  g0 = pin::computeGeneralizedGravity(*d.bare, data, q);
  // Phi_g, the gravity torques of the 1 kg payload alone: its weight at the gravity
  // acceleration that pass has just computed (what a pass over the arm with only the
  // payload's inertia computes, without its forward pass)
  d.payload_share(d.unit * data.a_gf[d.payload_joint], data);
  phi = d.phi;
}

void Dynamics::Impl::payload_share(pin::Force f, Data& kin) {
  const Model& model = *bare;
  phi.setZero();
  for (pin::JointIndex i = payload_joint; i > 0; i = model.parents[i]) {
    ForceStep::run(model.joints[i], kin.joints[i], ForceStep::ArgsType(f, phi));
    if (model.parents[i] > 0) f = kin.liMi[i].act(f);
  }
}

void Dynamics::gravity_with(const Eigen::Ref<const Eigen::VectorXd>& q, double mass,
                            Eigen::Ref<Eigen::VectorXd> out) {
  Impl& d = *impl_;
  if (!d.with) {
    d.with = std::make_unique<Model>(*d.bare);
    d.with_data = std::make_unique<Data>(*d.with);
  }
  // Gravity sees a body's mass and first moment only (the accelerations are linear): the
  // body of the joint is the mass M = m0 + m of both at their common centre of mass. Where M
  // all but vanishes (an estimate of minus the link's own mass) it has none: two passes.
  const pin::Inertia& unit = d.unit;
  const double m0 = d.nominal.mass(), m = mass * unit.mass(), total = m0 + m;
  if (!(std::abs(total) > 1e-6 * (std::abs(m0) + std::abs(m)))) {
    Eigen::VectorXd phi(q.size());
    gravity_terms(q, out, phi);
    out += mass * phi;
    return;
  }
  const Eigen::Vector3d lever = (m0 * d.nominal.lever() + m * unit.lever()) / total;
  d.with->inertias[d.payload_joint] = pin::Inertia(total, lever, pin::Symmetric3::Zero());
  out = pin::computeGeneralizedGravity(*d.with, *d.with_data, q);
}

void Dynamics::inverse_terms(const Eigen::Ref<const Eigen::VectorXd>& q,
                             const Eigen::Ref<const Eigen::VectorXd>& v,
                             const Eigen::Ref<const Eigen::VectorXd>& a,
                             Eigen::Ref<Eigen::VectorXd> kappa, Eigen::Ref<Eigen::VectorXd> phi) {
  Impl& d = *impl_;
  Data& data = d.bare_pass();
  kappa = pin::rnea(*d.bare, data, q, v, a);
  // the payload body's force I a_gf + v x* I v at the accelerations and velocities of that
  // pass, carried to the root: its RNEA without the forward pass
  const pin::Motion& vj = data.v[d.payload_joint];
  d.payload_share(d.unit * data.a_gf[d.payload_joint] + vj.cross(d.unit * vj), data);
  phi = d.phi;
}

// RNEA's forward step (Pinocchio's RneaForwardStep) with each product of two velocities
// shared between v and w: the body velocities V (from v) and W (from w), the bias
// (V x S w + W x S v) / 2 in place of V x S v, the force I A + (V x* I W + W x* I V) / 2 in
// place of I A + V x* I V. The loop's joints (revolute, prismatic) have no bias c(q, v).
// The joints' placements, V and I V come from the plant's ABA first pass at (q, v) (`kin`:
// the same numbers as this step's own would be; I V the plant's except on the payload's
// body, whose inertia there has the payload's); A, the forces and the torques go to `data`.
struct BilinearStep : pin::fusion::JointUnaryVisitorBase<BilinearStep> {
  typedef boost::fusion::vector<const Model&, const Data&, Data&, std::vector<pin::Motion>&,
                                pin::JointIndex, const Vec&, const Vec&>
      ArgsType;

  template <typename JointModel>
  static void algo(const pin::JointModelBase<JointModel>& jmodel,
                   pin::JointDataBase<typename JointModel::JointDataDerived>& jdata,
                   const Model& model, const Data& kin, Data& data,
                   std::vector<pin::Motion>& w_of, pin::JointIndex payload, const Vec& w,
                   const Vec& a) {
    const pin::JointIndex i = jmodel.id();
    const pin::JointIndex parent = model.parents[i];
    const pin::Motion sw = jdata.S() * jmodel.JointMappedVelocitySelector(w);
    const pin::Motion& vi = kin.v[i];
    w_of[i] = sw;
    if (parent > 0) w_of[i] += kin.liMi[i].actInv(w_of[parent]);
    data.a_gf[i] = 0.5 * ((vi ^ sw) + (w_of[i] ^ jdata.v()));
    data.a_gf[i] += jdata.S() * jmodel.JointMappedVelocitySelector(a);
    data.a_gf[i] += kin.liMi[i].actInv(data.a_gf[parent]);
    const pin::Inertia& inertia = model.inertias[i];
    data.f[i] = inertia * data.a_gf[i];
    const pin::Force momentum = i == payload ? inertia * vi : kin.h[i];
    data.f[i] += 0.5 * (vi.cross(inertia * w_of[i]) + w_of[i].cross(momentum));
  }
};

// RNEA's backward step (Pinocchio's RneaBackwardStep) on the placements and joints of `kin`.
struct BilinearBack : pin::fusion::JointUnaryVisitorBase<BilinearBack> {
  typedef boost::fusion::vector<const Model&, const Data&, Data&> ArgsType;

  template <typename JointModel>
  static void algo(const pin::JointModelBase<JointModel>& jmodel,
                   pin::JointDataBase<typename JointModel::JointDataDerived>& jdata,
                   const Model& model, const Data& kin, Data& data) {
    const pin::JointIndex i = jmodel.id();
    const pin::JointIndex parent = model.parents[i];
    jmodel.JointMappedVelocitySelector(data.tau) += jdata.S().transpose() * data.f[i];
    if (parent > 0) data.f[parent] += kin.liMi[i].act(data.f[i]);
  }
};

// The recursion of bilinear_terms up to the arm's own torques: kappa, and in the arm's Data
// each body's acceleration A (a_gf) and W (w_of), on the kept first pass at (q, v).
void Dynamics::Impl::bilinear_pass(const Vec& q, const Vec& v, const Vec& w, const Vec& a,
                                   Eigen::Ref<Eigen::VectorXd> kappa) {
  if (!prepared(q, v)) prepare(q, v);
  const Model& model = *bare;
  Data& kin = this->data;
  Data& out = bare_pass();
  const pin::JointIndex j = static_cast<pin::JointIndex>(payload_joint);
  w_of.resize(static_cast<std::size_t>(model.njoints));
  w_of[0].setZero();
  out.a_gf[0] = -model.gravity;
  for (pin::JointIndex i = 1; i < static_cast<pin::JointIndex>(model.njoints); ++i)
    BilinearStep::run(model.joints[i], kin.joints[i],
                      BilinearStep::ArgsType(model, kin, out, w_of, j, w, a));
  out.tau.setZero();
  for (pin::JointIndex i = static_cast<pin::JointIndex>(model.njoints) - 1; i > 0; --i)
    BilinearBack::run(model.joints[i], kin.joints[i], BilinearBack::ArgsType(model, kin, out));
  kappa = out.tau + model.armature.cwiseProduct(a);
}

void Dynamics::bilinear_terms(const Vec& q, const Vec& v, const Vec& w, const Vec& a,
                              Eigen::Ref<Eigen::VectorXd> kappa,
                              Eigen::Ref<Eigen::VectorXd> phi) {
  Impl& d = *impl_;
  d.bilinear_pass(q, v, w, a, kappa);
  // the payload body's force, its velocity products shared likewise, carried to the root
  const pin::JointIndex j = static_cast<pin::JointIndex>(d.payload_joint);
  const pin::Motion &vj = d.data.v[j], &wj = d.w_of[j];
  const pin::Force payload = d.unit * d.bare_data->a_gf[j] +
                             0.5 * (vj.cross(d.unit * wj) + wj.cross(d.unit * vj));
  d.payload_share(payload, d.data);
  phi = d.phi;
}

// RNEA's backward step for a body's regressor F (6 x 10): the joint's rows S^T F of the
// joint torque regressor (Pinocchio's JointTorqueRegressorBackwardStep).
struct ParameterStep : pin::fusion::JointUnaryVisitorBase<ParameterStep> {
  typedef boost::fusion::vector<const Eigen::Matrix<double, 6, 10>&, Eigen::MatrixXd&> ArgsType;

  template <typename JointModel>
  static void algo(const pin::JointModelBase<JointModel>& jmodel,
                   pin::JointDataBase<typename JointModel::JointDataDerived>& jdata,
                   const Eigen::Matrix<double, 6, 10>& F, Eigen::MatrixXd& out) {
    out.middleRows(jmodel.idx_v(), jmodel.nv()) = jdata.S().transpose() * F;
  }
};

void Dynamics::bilinear_parameter_terms(const Vec& q, const Vec& v, const Vec& w, const Vec& a,
                                        Eigen::Ref<Eigen::VectorXd> kappa,
                                        Eigen::MatrixXd& y) {
  Impl& d = *impl_;
  d.bilinear_pass(q, v, w, a, kappa);
  // the payload joint's body regressor with its velocity products shared: Y(V, A) is
  // quadratic in V, so 2 Y(V1, A) - Y(V2, A), V1 = (V + W) / (2 sqrt 2), V2 = (V - W) / 2,
  // is I A + (V x* I W + W x* I V) / 2 per parameter (adaptive/tracking.py's polarization,
  // at the one body)
  const pin::JointIndex j = static_cast<pin::JointIndex>(d.payload_joint);
  const pin::Motion &vj = d.data.v[j], &wj = d.w_of[j];
  const pin::Motion v1 = (vj + wj) * POLAR, v2 = (vj - wj) * 0.5;
  const pin::Motion& acc = d.bare_data->a_gf[j];
  Eigen::Matrix<double, 6, 10> F = 2.0 * pin::bodyRegressor(v1, acc);
  F -= pin::bodyRegressor(v2, acc);
  const Model& model = *d.bare;
  y.setZero(model.nv, 10);
  for (pin::JointIndex i = j; i > 0; i = model.parents[i]) {
    ParameterStep::run(model.joints[i], d.data.joints[i], ParameterStep::ArgsType(F, y));
    if (model.parents[i] > 0) pin::forceSet::se3Action(d.data.liMi[i], F, F);
  }
}

int Dynamics::payload_joint() const { return impl_->payload_joint; }

const RowMatrix& Dynamics::regressor(const Eigen::Ref<const Eigen::VectorXd>& q,
                                     const Eigen::Ref<const Eigen::VectorXd>& v,
                                     const Eigen::Ref<const Eigen::VectorXd>& a) {
  impl_->forget();  // the regressor's passes overwrite the plant's Data
  impl_->regressor = pin::computeJointTorqueRegressor(impl_->model, impl_->data, q, v, a);
  return impl_->regressor;
}

RowMatrix Dynamics::frame_positions(const Eigen::Ref<const RowMatrix>& qs, int joint,
                                   const Eigen::Matrix3d& R, const Eigen::Vector3d& p) const {
  const Model& model = *impl_->bare;
  if (qs.cols() != model.nq)
    throw std::invalid_argument("configurations must have " + std::to_string(model.nq) +
                                " columns, not " + std::to_string(qs.cols()));
  if (joint < 0 || joint >= model.njoints)
    throw std::invalid_argument("joint " + std::to_string(joint) + " is not a joint of the model");
  Data data(model);
  const pin::SE3 placement(R, p);
  RowMatrix out(qs.rows(), 3);
  for (Eigen::Index k = 0; k < qs.rows(); ++k) {
    pin::forwardKinematics(model, data, qs.row(k).transpose());
    out.row(k) = data.oMi[joint].act(placement).translation().transpose();
  }
  return out;
}

IKAttempt Dynamics::ik_attempt(const Eigen::Ref<const Eigen::VectorXd>& seed,
                               const Eigen::Vector3d& target, const Eigen::Matrix3d* rotation,
                               int joint, const Eigen::Matrix3d& R, const Eigen::Vector3d& p,
                               const IKSettings& s) const {
  const Model& model = *impl_->bare;
  if (seed.size() != model.nq)
    throw std::invalid_argument("seed must have " + std::to_string(model.nq) + " values");
  if (joint <= 0 || joint >= model.njoints)
    throw std::invalid_argument("joint " + std::to_string(joint) + " is not a joint of the model");
  Data data(model);
  const pin::SE3 frame(R, p);
  const pin::SE3 desired(rotation ? *rotation : Eigen::Matrix3d::Identity(), target);
  const int size = rotation ? 6 : 3;
  const int nv = model.nv;
  Eigen::Matrix<double, 6, Eigen::Dynamic> joint_jac(6, nv), frame_jac(6, nv);
  const Eigen::Matrix<double, 6, 6> to_frame = frame.toActionMatrixInverse();
  Eigen::MatrixXd jac(size, nv), normal(size, size);
  Eigen::VectorXd q = seed, err(size), step(nv);
  Eigen::Matrix<double, 6, 6> jlog;
  double error = INFINITY, best = INFINITY;
  int since = 0, k = 0;
  for (k = 0; k <= s.max_iterations; ++k) {
    pin::forwardKinematics(model, data, q);
    const pin::SE3 placement = data.oMi[static_cast<pin::JointIndex>(joint)] * frame;
    joint_jac.setZero();
    pin::computeJointJacobian(model, data, q, static_cast<pin::JointIndex>(joint), joint_jac);
    frame_jac.noalias() = to_frame * joint_jac;  // LOCAL, the frame's
    if (!rotation) {
      err = placement.translation() - target;
      jac.noalias() = placement.rotation() * frame_jac.topRows(3);  // LOCAL_WORLD_ALIGNED
    } else {
      const pin::SE3 gap = placement.actInv(desired);
      err = -pin::log6(gap).toVector();  // the frame's error, local
      pin::Jlog6(gap.inverse(), jlog);
      jac.noalias() = jlog * frame_jac;
    }
    error = err.norm();
    if (error <= s.tolerance || k == s.max_iterations) break;
    if (error < best * (1 - 1e-6)) {
      best = error;
      since = 0;
    } else if (++since >= s.stall) {  // a local minimum: no progress for `stall` iterations
      break;
    }
    normal.noalias() = jac * jac.transpose();
    normal.diagonal().array() += s.damping;
    step.noalias() = -jac.transpose() * normal.partialPivLu().solve(err);
    const double biggest = step.cwiseAbs().maxCoeff();
    if (biggest > s.max_step) step *= s.max_step / biggest;
    q += step;  // pin.integrate: the model's joints are revolute or prismatic, nq == nv
  }
  return IKAttempt{q, error, k};
}

}  // namespace payload_native
