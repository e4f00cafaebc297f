// The settings of one compiled run, as the Python side fills them by name (bindings.cpp binds
// each struct as a class and each enum by its names): the law (adaptive/laws.py's LawForm),
// the reference (adaptive/trajectory.py), the motor (robot/motors.py), the integrator
// (adaptive/integrators.py: IntegratorSettings) and how a run ended (RunStatus).
#pragma once

#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <mutex>
#include <stdexcept>
#include <string>

#include <Eigen/Core>

#include "dynamics.hpp"

namespace payload_native {

using Eigen::MatrixXd;
using Eigen::VectorXd;

// adaptive.integrators.RunStatus, and an interrupt (Ctrl-C) that the Python side raises.
enum class RunStatus { completed, diverged, step_underflow, out_of_budget, interrupted };
enum class ReferenceKind { set_point, quintic, set_points, samples };
// none: no saturation; line: Korayem's; current_limited: never beyond K1 (robot.motors.Drive)
enum class MotorKind { none, constant, line, current_limited };
enum class Method { dopri5, rk4 };
// A law's settings as its Python form (adaptive/laws.py: LawForm) states them: its kind (the
// `name` of one of laws.hpp's laws), its numbers and its matrices by name (a vector is a
// column); each law reads what it needs (laws.hpp), and says which name is missing.
struct LawSettings {
  std::string kind = "gravity";
  std::map<std::string, double> numbers;
  std::map<std::string, MatrixXd> matrices;
  bool friction = false;  // the arm's nominal friction at v_d added (adaptive/compensation.py)

  bool has(const std::string& name) const { return matrices.count(name) > 0; }
  double number(const std::string& name, double fallback) const {
    const auto it = numbers.find(name);
    return it == numbers.end() ? fallback : it->second;
  }
  const MatrixXd& matrix(const std::string& name) const {
    const auto it = matrices.find(name);
    if (it == matrices.end())
      throw std::invalid_argument("the law '" + kind + "' needs the matrix '" + name + "'");
    return it->second;
  }
};

struct ReferenceSettings {
  ReferenceKind kind = ReferenceKind::set_point;
  VectorXd q0, qf;         // set point (q0), quintic (q0 to qf over duration)
  double duration = 1.0;
  RowMatrix points;        // set points, a quintic `move` between each, `dwell` at each
  double dwell = 0.0, move = 1.0;
  VectorXd ts;             // samples: t, q, v, a (linear between them)
  RowMatrix qs, vs, accs;
};

struct MotorSettings {
  MotorKind kind = MotorKind::none;
  VectorXd stall, slope;
};

// A sampled controller (adaptive/sampling.py): the law at 1 / period Hz with a zero-order
// hold, the torque one sample late with `delay`, positions rounded to `resolution` per joint
// (0: read exactly; empty: no encoder) and velocities then by backward difference.
struct SamplingSettings {
  bool on = false;
  double period = 1e-3;
  bool delay = false;
  VectorXd resolution;
};

struct IntegratorSettings {
  Method method = Method::dopri5;
  double rtol = 1e-6, atol = 1e-7, max_step = 0.02;
  long max_steps = 200000, substeps = 1;
  double bound = 1e3;  // |q|, |v| beyond which the run has diverged
};

// The compiled twin of a robot.Arm: its dynamics, and the maps from the joint torque
// regressor to the gravity terms (Phi_g = Y P, G0 = Y pi).
struct NativeArm {
  Dynamics dynamics;
  MatrixXd mass_map;     // 10 (njoints - 1) x 1: the payload's shape, per kg
  MatrixXd moments_map;  // 10 (njoints - 1) x 4: per (m, m c) in the payload frame
  VectorXd params;       // 10 (njoints - 1): the arm's own parameters
  // the joints' friction (robot/drives.py): b v + f_c tanh(v / width), taken from the
  // motors' torque before ABA (the plant's one place for it); off when `friction` is false
  bool friction = false;
  VectorXd viscous, coulomb, width;
  // held by torque_parts, the call the toolkit makes from Python on `dynamics` itself (its
  // Data; the loop runs on a copy): the bindings' other such calls are not thread-safe
  std::mutex busy;
};

constexpr double AT_START = 1e-9;  // s: a root this close to a step's start is already made

inline std::string format(const char* fmt, double a) {
  char buf[64];
  std::snprintf(buf, sizeof buf, fmt, a);
  return buf;
}

}  // namespace payload_native
