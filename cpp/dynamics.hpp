// The arm's dynamics for the compiled closed loop: a Pinocchio model built from the Python
// Arm's joints, placements and inertias, behind an interface that does not include
// Pinocchio (so that the loop and its bindings compile in seconds, the algorithms once).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace payload_native {

using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// 1 / (2 sqrt 2): the polarization's velocity (v + w) / (2 sqrt 2) (adaptive/tracking.py's)
constexpr double POLAR = 0.35355339059327373;

// One joint of the kinematic tree, as Pinocchio's Python model states it.
struct JointSpec {
  int parent;              // index of the parent joint (0: the universe)
  std::string type;        // Pinocchio's short name, e.g. "JointModelRZ"
  Eigen::Vector3d axis;    // for the unaligned joints
  Eigen::Matrix3d rotation;     // placement in the parent joint's frame
  Eigen::Vector3d translation;
  double mass;             // the body's inertia in the joint's frame
  Eigen::Vector3d lever;
  Eigen::Matrix3d inertia;  // about the centre of mass
};

// One attempt of robot/ik.py's inverse kinematics (its _solve): the configuration reached,
// the pose error left there (m, and rad with an orientation) and the iterations taken.
struct IKAttempt {
  Eigen::VectorXd q;
  double error;
  int iterations;
};

// robot/ik.py's settings of one attempt: the error to stop at, the iterations, the damping
// of the least squares, the iterations without progress that end it, the largest step.
struct IKSettings {
  double tolerance = 1e-10;
  int max_iterations = 300;
  double damping = 1e-8;
  int stall = 20;
  double max_step = 0.5;
};

class Dynamics {
 public:
  // Throws std::invalid_argument naming a joint type it cannot build.
  // `unit`: the payload of 1 kg in its joint's frame (its mass, lever and inertia in the
  // JointSpec's fields; the rest of it unused).
  Dynamics(const std::vector<JointSpec>& joints, const Eigen::VectorXd& armature,
           const Eigen::Vector3d& gravity, int payload_joint, const JointSpec& unit);
  ~Dynamics();
  Dynamics(const Dynamics& other);
  Dynamics& operator=(const Dynamics&) = delete;

  int nv() const;
  int njoints() const;
  // Set the payload joint's inertia (the arm's own body plus the payload).
  void set_payload_inertia(double mass, const Eigen::Vector3d& lever,
                           const Eigen::Matrix3d& inertia);
  // Forward dynamics (ABA): the accelerations into `a`. Its first pass (the joints'
  // placements, the bodies' velocities and momenta at (q, v)) is kept: bilinear_terms at the
  // same (q, v) uses it, and, made by bilinear_terms first, this ABA does not make it again.
  void aba(const Eigen::Ref<const Eigen::VectorXd>& q,
           const Eigen::Ref<const Eigen::VectorXd>& v,
           const Eigen::Ref<const Eigen::VectorXd>& tau, Eigen::Ref<Eigen::VectorXd> a);
  // The joint torque regressor Y(q, 0, 0), nv x 10 (njoints - 1), of the model as built
  // (the arm's own, without the payload).
  const RowMatrix& gravity_regressor(const Eigen::Ref<const Eigen::VectorXd>& q);
  // Gravity torques at q of the arm's own model (G0) and of the 1 kg payload alone (Phi_g),
  // by RNEA: cheaper than the regressor where only those two are needed.
  void gravity_terms(const Eigen::Ref<const Eigen::VectorXd>& q, Eigen::Ref<Eigen::VectorXd> g0,
                     Eigen::Ref<Eigen::VectorXd> phi);
  // Positions (N x 3) in the world frame of a frame on `joint` at (R, p) in that joint's
  // frame, at the configurations qs (N x nq); its own Data (thread-safe).
  RowMatrix frame_positions(const Eigen::Ref<const RowMatrix>& qs, int joint,
                            const Eigen::Matrix3d& R, const Eigen::Vector3d& p) const;
  // One attempt of robot/ik.py's inverse kinematics from `seed`: damped least squares on the
  // Jacobian of the frame on `joint` at (R, p), towards `target` (its position only where
  // `rotation` is null, else the pose, by log6 and Jlog6); its own Data (thread-safe).
  IKAttempt ik_attempt(const Eigen::Ref<const Eigen::VectorXd>& seed,
                       const Eigen::Vector3d& target, const Eigen::Matrix3d* rotation, int joint,
                       const Eigen::Matrix3d& R, const Eigen::Vector3d& p,
                       const IKSettings& settings) const;
  // G0 + Phi_g m at q in one gravity pass (the arm's own model with m kg of the payload).
  void gravity_with(const Eigen::Ref<const Eigen::VectorXd>& q, double mass,
                    Eigen::Ref<Eigen::VectorXd> out);
  // The inverse dynamics at (q, v, a) of the arm's own model (kappa, by RNEA) and of the 1 kg
  // payload alone (phi: the payload's force through RNEA's backward pass), as
  // gravity_terms does for gravity alone.
  void inverse_terms(const Eigen::Ref<const Eigen::VectorXd>& q,
                     const Eigen::Ref<const Eigen::VectorXd>& v,
                     const Eigen::Ref<const Eigen::VectorXd>& a, Eigen::Ref<Eigen::VectorXd> kappa,
                     Eigen::Ref<Eigen::VectorXd> phi);
  // As inverse_terms, with the velocity terms shared between two velocities: M(q) a +
  // B(q; v, w) + g(q) of the arm's own model (kappa) and of the 1 kg payload alone (phi), B the
  // symmetric bilinear form of the Coriolis and centrifugal torques (B(v, v) = C(q, v) v, and
  // B(v, w) = C(q, v) w for C by Christoffel symbols): Slotine-Li's reference torques in one
  // recursion, each product of two velocities in RNEA replaced by the mean of its two orders,
  // on the kinematics of the plant's ABA first pass at (q, v) (made here if not kept).
  void bilinear_terms(const Eigen::Ref<const Eigen::VectorXd>& q,
                      const Eigen::Ref<const Eigen::VectorXd>& v,
                      const Eigen::Ref<const Eigen::VectorXd>& w,
                      const Eigen::Ref<const Eigen::VectorXd>& a,
                      Eigen::Ref<Eigen::VectorXd> kappa, Eigen::Ref<Eigen::VectorXd> phi);
  // As bilinear_terms, with the payload joint's body's ten inertial parameters in place of
  // the 1 kg payload: kappa, and y (nv x 10) the joint torque regressor's columns of that
  // body at the same shared velocity products (Slotine-Li estimating the payload's moments
  // or its rigid body), in the same recursion.
  void bilinear_parameter_terms(const Eigen::Ref<const Eigen::VectorXd>& q,
                                const Eigen::Ref<const Eigen::VectorXd>& v,
                                const Eigen::Ref<const Eigen::VectorXd>& w,
                                const Eigen::Ref<const Eigen::VectorXd>& a,
                                Eigen::Ref<Eigen::VectorXd> kappa, Eigen::MatrixXd& y);
  // The joint that carries the payload (its index in the model, 1-based).
  int payload_joint() const;
  // Pinocchio's pin::aba itself, on a Data of its own (the benchmarks' floor).
  void aba_reference(const Eigen::Ref<const Eigen::VectorXd>& q,
                     const Eigen::Ref<const Eigen::VectorXd>& v,
                     const Eigen::Ref<const Eigen::VectorXd>& tau, Eigen::Ref<Eigen::VectorXd> a);
  // Drop the kept first pass (the benchmarks' timers: each call then makes its own).
  void forget();
  // The joint torque regressor Y(q, v, a), nv x 10 (njoints - 1).
  const RowMatrix& regressor(const Eigen::Ref<const Eigen::VectorXd>& q,
                             const Eigen::Ref<const Eigen::VectorXd>& v,
                             const Eigen::Ref<const Eigen::VectorXd>& a);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace payload_native
