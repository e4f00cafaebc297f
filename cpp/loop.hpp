// The closed loop's right-hand side (adaptive/plant.py, the laws of adaptive/laws.py): the
// law's demand, the motor's clipping, ABA, the estimate's rate; with a constant q_d the law
// is the affine c + K x and the saturation's switching functions affine too.
//
// The state is x = (q, v, z), z the controller's estimate (empty for PD). The paper's law's
// torque is Kp (q_d - q) + Kv (v_d - v) + Phi(q_d) z + G0(q_d) (Phi z = Phi theta_guess for
// PD). The tracking laws (adaptive/tracking.py), with e = q_d - q:
//   DCAL:       kappa_d + Phi_d z + Kp e + Kv r + k_n |e|^2 r, r = de + Lambda e,
//               z' = gamma Phi_d^T r, kappa_d and Phi_d at (q_d, v_d, a_d);
//   Slotine-Li: kappa_r + Phi_r z + K s, s = de + Lambda e, z' = gamma Phi_r^T s, kappa_r and
//               Phi_r the torques M a_r + C(q, v) v_r + g at the state (C by Christoffel
//               symbols, from two RNEA passes: 2 RNEA(q, u1, a_r) - RNEA(q, u2, a_r) with
//               u1 = (v + v_r) / (2 sqrt 2), u2 = (v - v_r) / 2).
#pragma once

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "motor.hpp"
#include "reference.hpp"
#include "settings.hpp"

namespace payload_native {

constexpr double POLAR = 0.35355339059327373;  // 1 / (2 sqrt 2), adaptive/tracking.py's

struct Loop {
  NativeArm& arm;
  Dynamics plant;
  Reference ref;
  Motor motor;
  int n, nz, dim;
  LawKind kind = LawKind::gravity;
  bool adaptive;
  MatrixXd Kp, Kv;
  double guess, ge, gs, lower, upper;
  bool moments;
  // gravity terms at the current t (constant: set once)
  bool constant;
  VectorXd qd, vd, g0;
  MatrixXd phi;  // n x k
  double terms_t = std::nan("");
  long terms_held = -1;  // the stretch of rest the terms were computed in (-1: none)
  // affine form (constant reference): u = c + K x
  VectorXd c;
  MatrixXd K;
  // switching functions: affine d + G x (constant reference) or the generic form
  bool limited = false;
  VectorXd d;
  MatrixXd G;
  std::vector<int> moving;
  // the tracking laws: Lambda, k_n, gamma; a_d, kappa, and s (r for DCAL) at the last state
  MatrixXd Lam, pmap, phi2;
  double kn = 0.0, gamma = 0.0;
  bool compensate = false;  // the nominal friction at v_d added to the demand
  VectorXd ad, kappa, s, phi_mass, de, vr, ar, u1, u2, kappa2;
  // work
  VectorXd u, tau, acc, e;
  long nfev = 0;
  // a sampled controller (adaptive/sampling.py: Controller): the torque held, the estimate's
  // pending Euler step, the last reading, the torques held from each sample time on
  bool sampled = false, delay = false, has_previous = false, has_pending = false;
  bool has_read = false, encoder = false;
  double period = 1e-3;
  VectorXd held, previous, pending, last_read, resolution, xm, speed;
  std::vector<double> sample_t;
  std::vector<VectorXd> sample_u;

  Loop(NativeArm& a, int nv, int nz_) : arm(a), plant(a.dynamics), n(nv), nz(nz_) {
    dim = 2 * n + nz;
    u.resize(n);
    tau.resize(n);
    acc.resize(n);
    e.resize(n);
    qd.resize(n);
    vd.resize(n);
    ad = VectorXd::Zero(n);
    kappa.resize(n);
    kappa2.resize(n);
    phi_mass.resize(n);
    s.resize(n);
  }

  // The law, the reference and the motor of a run; at a constant reference the law's affine
  // form and the switching functions are built here.
  void configure(const LawSettings& law, const ReferenceSettings& reference,
                 const MotorSettings& motor_settings) {
    kind = law.kind;
    compensate = law.friction && arm.friction;
    adaptive = law.adaptive;
    Kp = law.kp;
    Kv = law.kv;
    guess = law.guess;
    ge = law.gamma_eps0;
    gs = law.gamma_sign;
    lower = law.lower;
    upper = law.upper;
    moments = law.moments;
    ref = Reference(reference);
    motor = Motor(motor_settings);
    if (kind != LawKind::gravity) configure_tracking(law);
    constant = ref.kind == ReferenceKind::set_point && kind == LawKind::gravity;
    if (constant) {
      qd = ref.q0;
      vd.setZero();
      phi = law.phi;
      g0 = law.g0;
      build_affine();
    }
    build_projection();
    if (uses_switch()) build_switch();
  }

  void configure_tracking(const LawSettings& law) {
    adaptive = true;
    Lam = law.lam;
    kn = law.kn;
    gamma = law.gamma;
    pmap = law.pmap;
    phi.resize(n, nz);
    phi2.resize(n, nz);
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
  void sample(double t, VectorXd& x) {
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

  // The reference's terms at t: q_d, v_d (and a_d for the tracking laws); the paper's law's
  // gravity terms, DCAL's kappa_d and Phi_d (both once per stretch of rest).
  void terms(double t) {
    if (constant || t == terms_t) return;
    const long held = ref.held(t);
    if (held >= 0 && held == terms_held) {
      terms_t = t;
      return;
    }
    if (kind != LawKind::gravity) {
      ref.at(t, qd, vd, &ad);
      if (kind == LawKind::dcal) inverse(qd, vd, ad, kappa, phi);
    } else {
      ref.at(t, qd, vd);
      gravity(qd);
    }
    terms_t = t;
    terms_held = held;
  }

  // kappa (the arm's own RNEA) and Phi (the payload's parameters) at (q, v, a)
  void inverse(const Eigen::Ref<const VectorXd>& q, const Eigen::Ref<const VectorXd>& v,
               const Eigen::Ref<const VectorXd>& a, VectorXd& k, MatrixXd& p) {
    if (pmap.size() == 0) {  // the mass: RNEA and the payload's own backward pass
      plant.inverse_terms(q, v, a, k, p.col(0));
      return;
    }
    // moments, rigid: kappa by RNEA, Phi from the regressor's payload columns
    plant.inverse_terms(q, v, a, k, phi_mass);
    p.noalias() = plant.regressor(q, v, a) * pmap;
  }

  // Slotine-Li's terms at (t, x): s, kappa_r and Phi_r, as adaptive/tracking.py forms them.
  void slotine_li(double t, const VectorXd& x) {
    terms(t);
    e = qd - x.head(n);
    de = vd - x.segment(n, n);
    s.noalias() = Lam * e;
    vr = vd + s;
    ar = ad;
    ar.noalias() += Lam * de;
    s += de;
    u1 = (x.segment(n, n) + vr) * POLAR;
    u2 = (x.segment(n, n) - vr) * 0.5;
    inverse(x.head(n), u1, ar, kappa, phi);
    inverse(x.head(n), u2, ar, kappa2, phi2);
    kappa = 2.0 * kappa - kappa2;
    phi = 2.0 * phi - phi2;
  }

  void gravity(const VectorXd& qd) {
    if (moments) {  // four columns: from the regressor (the run's own copy: thread-safe)
      const RowMatrix& Y = plant.gravity_regressor(qd);
      phi = Y * arm.moments_map;
      g0 = Y * arm.params;
    } else {  // G0 and Phi_g by two gravity passes (as Y pi and Y P, at a fraction of the cost)
      g0.resize(n);
      phi.resize(n, 1);
      plant.gravity_terms(qd, g0, phi.col(0));
    }
  }

  void build_affine() {
    // tau = c + K x: PD c = Kp q_d + Phi guess + G0, K = [-Kp, -Kv];
    // adaptive c = Kp q_d + G0, K = [-Kp, -Kv, Phi]
    c = Kp * qd + g0;
    if (!adaptive) c += phi.col(0) * guess;
    K.resize(n, dim);
    K.leftCols(n) = -Kp;
    K.middleCols(n, n) = -Kv;
    if (adaptive) K.rightCols(nz) = phi;
  }

  // The projected estimate's bounds (adaptive/integrators.py: Bounds): the finite ones,
  // with the sign of their switching function x_m - lower, upper - x_m.
  std::vector<std::pair<double, double>> bound_rows;  // (bound, sign)

  void build_projection() {
    bound_rows.clear();
    if (!adaptive) return;
    if (std::isfinite(lower)) bound_rows.emplace_back(lower, 1.0);
    if (std::isfinite(upper)) bound_rows.emplace_back(upper, -1.0);
  }

  bool projecting() const { return !bound_rows.empty(); }

  // Put the estimate on a bound it has crossed, or would reach within AT_START at its rate,
  // while it moves towards it (Bounds.snap); true if x changed.
  bool snap(VectorXd& x, double rate) const {
    double& m = x[2 * n];
    if (rate <= 0.0 && m != lower && (m < lower || m - lower <= -rate * AT_START)) {
      m = lower;
      return true;
    }
    if (rate >= 0.0 && m != upper && (m > upper || upper - m <= rate * AT_START)) {
      m = upper;
      return true;
    }
    return false;
  }

  void clip_estimate(VectorXd& x) const {
    if (projecting()) x[2 * n] = std::min(std::max(x[2 * n], lower), upper);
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
    const auto v = vd.array();
    out.array() += arm.viscous.array() * v + arm.coulomb.array() * (v / arm.width.array()).tanh();
  }

  // the torque demand u at (t, x)
  void demand(double t, const VectorXd& x, VectorXd& out) {
    demand_law(t, x, out);
    feedforward(out);
  }

  void demand_law(double t, const VectorXd& x, VectorXd& out) {
    if (kind == LawKind::dcal) {
      terms(t);
      e = qd - x.head(n);
      s.noalias() = Lam * e;
      s += vd - x.segment(n, n);
      out = kappa;
      out.noalias() += phi * x.tail(nz);
      out.noalias() += Kp * e;
      out.noalias() += Kv * s;
      out += (kn * e.dot(e)) * s;
      return;
    }
    if (kind == LawKind::slotine_li) {
      slotine_li(t, x);
      out = kappa;
      out.noalias() += phi * x.tail(nz);
      out.noalias() += Kv * s;
      return;
    }
    if (constant) {
      out.noalias() = K * x;
      out += c;
      return;
    }
    terms(t);
    out.noalias() = Kp * (qd - x.head(n));
    out.noalias() += Kv * (vd - x.segment(n, n));
    if (adaptive)
      out.noalias() += phi * x.tail(nz);
    else
      out += phi.col(0) * guess;
    out += g0;
  }

  // The demand on the output grid: as demand(), but along a moving reference the gravity
  // compensation G0 + Phi_g m (m the estimate or the guess) comes from one gravity pass of
  // the arm with that payload, not two (the grid is denser than the evaluations).
  void grid_demand(double t, const VectorXd& x, VectorXd& out) {
    if (constant || moments || kind != LawKind::gravity || ref.held(t) >= 0) {
      demand(t, x, out);
      return;
    }
    ref.at(t, qd, vd);
    terms_t = std::nan("");  // qd, vd now belong to t; G0, Phi_g do not
    plant.gravity_with(qd, adaptive ? x[2 * n] : guess, out);
    out.noalias() += Kp * (qd - x.head(n));
    out.noalias() += Kv * (vd - x.segment(n, n));
    feedforward(out);
  }

  // the estimate's rate (eq 40; the tracking laws' gamma Phi^T s with the s and Phi of the
  // demand just computed at (t, x)), projected on the mass
  void rate(double t, const VectorXd& x, Eigen::Ref<VectorXd> r) {
    if (kind != LawKind::gravity) {
      r.noalias() = phi.transpose() * s;
      r *= gamma;
      const double mass = x[2 * n];
      if ((r[0] > 0.0 && mass >= upper) || (r[0] < 0.0 && mass <= lower)) r[0] = 0.0;
      return;
    }
    terms(t);
    e = qd - x.head(n);
    const double scale = ge / (1.0 + std::sqrt(e.dot(e)));
    r.noalias() = phi.transpose() * e;
    r *= scale;
    r.noalias() += gs * (phi.transpose() * (vd - x.segment(n, n)));
    const double mass = x[2 * n];
    if ((r[0] > 0.0 && mass >= upper) || (r[0] < 0.0 && mass <= lower)) r[0] = 0.0;
  }

  void rhs(double t, const VectorXd& x, Eigen::Ref<VectorXd> dx) {
    ++nfev;
    if (sampled)
      u = held;
    else
      demand(t, x, u);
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

  void g(double t, const VectorXd& x, VectorXd& out) {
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
    demand(t, x, u);
    motor_switch(u, x, out);
  }

  // the blow-up check (adaptive/integrators.py: blowup_check); empty when the state is sane
  std::string check(double t, const VectorXd& x, double bound) const {
    if (x.dot(x) <= bound * bound) return "";
    const double worst = x.cwiseAbs().maxCoeff();
    const double worst_qv = x.head(2 * n).cwiseAbs().maxCoeff();
    if (worst < INFINITY && worst_qv <= bound) return "";
    if (!x.allFinite()) return "state is not finite at t = " + format("%.4g", t) + " s";
    return "state left the sane bound |q|, |v| <= " + format("%g", bound) + " at t = " +
           format("%.4g", t) + " s (" + format("%.3g", worst_qv) + ")";
  }
};

}  // namespace payload_native
