// The closed loop's right-hand side (adaptive/plant.py) for one law (laws.hpp): the law's
// demand, the nominal friction's feedforward, the motor's clipping, the joints' friction, ABA,
// the estimate's rate and its projection; a sampled controller (adaptive/sampling.py). With a
// constant q_d the law is the affine c + K x and the saturation's switching functions affine
// too. The state is x = (q, v, z), z the controller's estimate (empty for PD). The loop is
// compiled once per law (Loop<Law>); the integrators see it as a System (system.hpp).
#pragma once

#include <limits>
#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "laws.hpp"
#include "motor.hpp"
#include "reference.hpp"
#include "settings.hpp"
#include "system.hpp"

namespace payload_native {

template <class Law>
struct Loop final : System {
  NativeArm& arm;
  Dynamics plant;
  Reference ref;
  Motor motor;
  Law law;
  // affine form (constant reference): u = c + K x
  VectorXd c;
  MatrixXd K;
  // switching functions: affine d + G x (constant reference) or the generic form
  bool limited = false;
  std::vector<int> moving;
  bool compensate = false;  // the nominal friction at v_d added to the demand
  // work
  VectorXd u, tau, acc;
  // where u was last computed (rhs or g): Dormand-Prince's last stage is at the accepted
  // step's end, where the switching functions are evaluated next: its demand is reused
  double u_t = std::numeric_limits<double>::quiet_NaN();
  VectorXd u_x;
  // a sampled controller (adaptive/sampling.py: Controller): the torque held, the estimate's
  // pending Euler step, the last reading, the torques held from each sample time on
  bool delay = false, has_previous = false, has_pending = false;
  bool has_read = false, encoder = false;
  double period = 1e-3;
  VectorXd held, previous, pending, last_read, resolution, xm, speed;
  std::vector<double> sample_t;
  std::vector<VectorXd> sample_u;

  Loop(NativeArm& a, int nv, int nz_) : arm(a), plant(a.dynamics) {
    n = nv;
    nz = nz_;
    dim = 2 * n + nz;
    u.resize(n);
    tau.resize(n);
    acc.resize(n);
  }

  // The law, the reference and the motor of a run; at a constant reference the law's affine
  // form and the switching functions are built here.
  void configure(const LawSettings& settings, const ReferenceSettings& reference,
                 const MotorSettings& motor_settings) {
    ref = Reference(reference);
    motor = Motor(motor_settings);
    law.configure(settings, LawContext{&arm, &plant, &ref, n, nz});
    compensate = settings.friction && arm.friction;
    constant = law.constant;
    if constexpr (Law::affine_form) {
      if (constant) law.affine(c, K);
    }
    bounds(nz > 0, settings.number("lower", -INFINITY), settings.number("upper", INFINITY));
    if (uses_switch()) build_switch();
  }

  bool uses_switch() const {
    if (sampled)  // the held torque's clip kinks only where the bounds move with v
      return motor.kind == MotorKind::line || motor.kind == MotorKind::current_limited;
    return motor.kind != MotorKind::none || projecting();
  }

  void configure_sampling(const SamplingSettings& s) {
    sampled = s.on;
    if (!sampled) return;
    period = s.period;
    delay = s.delay;
    encoder = s.resolution.size() == n;
    if (encoder) resolution = s.resolution;
    held = VectorXd::Zero(n);
  }

  // The encoders' reading of (q, v) in xm: q rounded, v by backward difference.
  void read() {
    if (!encoder) return;
    for (int i = 0; i < n; ++i) {
      const double r = resolution[i];
      if (r > 0.0) xm[i] = std::nearbyint(xm[i] / r) * r;
    }
    speed = xm.segment(n, n);
    if (has_read)
      for (int i = 0; i < n; ++i)
        if (resolution[i] > 0.0) speed[i] = (xm[i] - last_read[i]) / period;
    last_read = xm.head(n);
    has_read = true;
    xm.segment(n, n) = speed;
  }

  // A sample at t (the integrators' on_stop): the estimate's pending step taken and
  // projected, the state read, the law's torque computed and held (or the previous one).
  void sample(double t, VectorXd& x) override {
    if (has_pending && nz > 0) {
      x.tail(nz) += pending;
      clip_estimate(x);
    }
    xm = x;
    read();
    demand(t, xm, u);
    if (nz > 0) {
      pending.resize(nz);
      rate(t, xm, pending);
      pending *= period;
      has_pending = true;
    }
    held = (delay && has_previous) ? previous : u;
    previous = u;
    has_previous = true;
    sample_t.push_back(t);
    sample_u.push_back(held);
  }

  // The torque held at t (the one applied just after a sample).
  void held_at(double t, VectorXd& out) const {
    const auto it = std::upper_bound(sample_t.begin(), sample_t.end(), t + 1e-12);
    long i = static_cast<long>(it - sample_t.begin()) - 1;
    if (i < 0) i = 0;
    out = sample_u[static_cast<std::size_t>(i)];
  }

  long motor_rows_sampled() const { return limited ? 5 * n : 2 * n; }

  long motor_rows() const {
    if (motor.kind == MotorKind::none) return 0;
    return limited ? (constant ? 4 * n + static_cast<long>(moving.size()) : 5 * n) : 2 * n;
  }

  void build_switch() {
    // g = (upper - u, u - lower) with the bounds +-K1 - K2 v; the current-limited drive has
    // both lines of each bound and v_i itself (adaptive/plant.py: Plant.switch); then the
    // projected estimate's bounds (adaptive/integrators.py: _with_bounds)
    limited = motor.kind == MotorKind::current_limited;
    moving.clear();
    if (limited)
      for (int i = 0; i < n; ++i)
        if (motor.slope[i] > 0) moving.push_back(i);
    if (!constant) return;
    const long m = motor_rows();
    const long rows = m + static_cast<long>(bound_rows.size());
    d.resize(rows);
    G = MatrixXd::Zero(rows, dim);
    for (std::size_t j = 0; j < bound_rows.size(); ++j) {
      d[m + static_cast<long>(j)] = -bound_rows[j].second * bound_rows[j].first;
      G(m + static_cast<long>(j), 2 * n) = bound_rows[j].second;
    }
    if (motor.kind == MotorKind::none) return;
    MatrixXd S = MatrixXd::Zero(n, dim);
    for (int i = 0; i < n; ++i) S(i, n + i) = motor.slope[i];
    d.head(n) = motor.stall - c;
    d.segment(n, n) = c + motor.stall;
    G.topRows(n) = -K - S;
    G.middleRows(n, n) = K + S;
    if (limited) {
      d.segment(2 * n, n) = motor.stall - c;
      d.segment(3 * n, n) = c + motor.stall;
      G.middleRows(2 * n, n) = -K;
      G.middleRows(3 * n, n) = K;
      for (std::size_t j = 0; j < moving.size(); ++j) {
        d[4 * n + j] = 0.0;
        G(4 * n + j, n + moving[j]) = 1.0;
      }
    }
  }

  // the nominal friction at v_d (adaptive/compensation.py), added to a demand
  void feedforward(VectorXd& out) const {
    if (!compensate || constant) return;
    const auto v = law.vd.array();
    out.array() += arm.viscous.array() * v + arm.coulomb.array() * (v / arm.width.array()).tanh();
  }

  // the torque demand u at (t, x)
  void demand(double t, const VectorXd& x, VectorXd& out) {
    if (constant) {
      out.noalias() = K * x;
      out += c;
      return;
    }
    law.demand(t, x, out);
    feedforward(out);
  }

  // The demand on the output grid (a law may have a cheaper form there).
  void grid_demand(double t, const VectorXd& x, VectorXd& out) {
    if (constant) {
      demand(t, x, out);
      return;
    }
    law.grid_demand(t, x, out);
    feedforward(out);
  }

  // the estimate's rate, projected on the mass (after demand at the same (t, x))
  void rate(double t, const VectorXd& x, Eigen::Ref<VectorXd> r) {
    law.rate(t, x, r);
    project(x, r);
  }

  void rhs(double t, const VectorXd& x, Eigen::Ref<VectorXd> dx) override {
    ++nfev;
    if (sampled) {
      u = held;
    } else {
      demand(t, x, u);
      u_t = t;
      u_x = x;
    }
    motor.clip(u, x.segment(n, n), tau);
    if (arm.friction) {
      const auto v = x.segment(n, n).array();
      tau.array() -= arm.viscous.array() * v + arm.coulomb.array() * (v / arm.width.array()).tanh();
    }
    plant.aba(x.head(n), x.segment(n, n), tau, acc);
    dx.head(n) = x.segment(n, n);
    dx.segment(n, n) = acc;
    if (nz > 0) {
      if (sampled)
        dx.tail(nz).setZero();
      else
        rate(t, x, dx.tail(nz));
    }
  }

  // The motor's switching rows for the torque `torque` at x (the generic form: the bounds
  // +-K1 - K2 v, and for the current-limited drive both lines and v_i itself).
  void motor_switch(const VectorXd& torque, const VectorXd& x, VectorXd& out) const {
    for (int i = 0; i < n; ++i) {
      const double v = x[n + i], line = motor.slope[i] * v;
      out[i] = motor.stall[i] - line - torque[i];
      out[n + i] = torque[i] + motor.stall[i] + line;
      if (limited) {
        out[2 * n + i] = motor.stall[i] - torque[i];
        out[3 * n + i] = torque[i] + motor.stall[i];
        out[4 * n + i] = v;
      }
    }
  }

  void g(double t, const VectorXd& x, VectorXd& out) override {
    if (sampled) {  // the held torque against bounds that move with v
      out.resize(motor_rows_sampled());
      motor_switch(held, x, out);
      return;
    }
    if (constant) {
      out.noalias() = G * x;
      out += d;
      return;
    }
    const long m = motor_rows();
    out.resize(m + static_cast<long>(bound_rows.size()));
    for (std::size_t j = 0; j < bound_rows.size(); ++j)
      out[m + static_cast<long>(j)] = bound_rows[j].second * (x[2 * n] - bound_rows[j].first);
    if (motor.kind == MotorKind::none) return;
    if (!(t == u_t && x.size() == u_x.size() && x == u_x)) {  // not where u was computed
      demand(t, x, u);
      u_t = t;
      u_x = x;
    }
    motor_switch(u, x, out);
  }
};

}  // namespace payload_native
