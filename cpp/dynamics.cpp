// Pinocchio's algorithms (header-only) for the compiled closed loop.
#include "dynamics.hpp"

#include <stdexcept>

#include "pinocchio/algorithm/aba.hpp"
#include "pinocchio/algorithm/regressor.hpp"
#include "pinocchio/algorithm/rnea.hpp"
#include "pinocchio/multibody.hpp"

namespace payload_native {

namespace pin = pinocchio;

struct Dynamics::Impl {
  pin::Model model;  // the plant: the arm with the payload of the run
  pin::Data data;
  int payload_joint = 0;
  pin::Inertia nominal;
  Eigen::VectorXd zero;
  RowMatrix regressor;
  // the arm's own model and the payload alone, shared by the copies (read only); their
  // Data made by a copy when it first needs them
  std::shared_ptr<const pin::Model> bare, unit;
  std::unique_ptr<pin::Data> bare_data, unit_data;
};

static pin::JointModel joint_model(const JointSpec& spec) {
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
  pin::Model& model = impl_->model;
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
  impl_->data = pin::Data(model);
  impl_->zero = Eigen::VectorXd::Zero(model.nv);
  impl_->bare = std::make_shared<const pin::Model>(model);
  auto alone = std::make_shared<pin::Model>(model);
  for (auto& inertia : alone->inertias) inertia = pin::Inertia::Zero();
  alone->inertias[payload_joint] = pin::Inertia(unit.mass, unit.lever, pin::Symmetric3(unit.inertia));
  impl_->unit = alone;
}

Dynamics::~Dynamics() = default;

Dynamics::Dynamics(const Dynamics& other) : impl_(new Impl) {
  impl_->model = other.impl_->model;
  impl_->data = pin::Data(impl_->model);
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
}

void Dynamics::aba(const Eigen::Ref<const Eigen::VectorXd>& q,
                   const Eigen::Ref<const Eigen::VectorXd>& v,
                   const Eigen::Ref<const Eigen::VectorXd>& tau, Eigen::Ref<Eigen::VectorXd> a) {
  a = pin::aba(impl_->model, impl_->data, q, v, tau);
}

const RowMatrix& Dynamics::gravity_regressor(const Eigen::Ref<const Eigen::VectorXd>& q) {
  impl_->regressor =
      pin::computeJointTorqueRegressor(impl_->model, impl_->data, q, impl_->zero, impl_->zero);
  return impl_->regressor;
}

void Dynamics::gravity_terms(const Eigen::Ref<const Eigen::VectorXd>& q,
                             Eigen::Ref<Eigen::VectorXd> g0, Eigen::Ref<Eigen::VectorXd> phi) {
  if (!impl_->bare_data) {
    impl_->bare_data = std::make_unique<pin::Data>(*impl_->bare);
    impl_->unit_data = std::make_unique<pin::Data>(*impl_->unit);
  }
  g0 = pin::computeGeneralizedGravity(*impl_->bare, *impl_->bare_data, q);
  phi = pin::computeGeneralizedGravity(*impl_->unit, *impl_->unit_data, q);
}

}  // namespace payload_native
