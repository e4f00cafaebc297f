// The control laws of the compiled loop, one struct each, with the Python law it mirrors:
//   gravity     the paper's PD and adaptive PD (adaptive/laws.py): Kp (q_d - q) + Kv (v_d - v)
//               + Phi(q_d) z + G0(q_d) (Phi z = Phi theta_guess for PD), z' by eq (40);
//   dcal        DCAL (adaptive/tracking.py): kappa_d + Phi_d z + Kp e + Kv r + k_n |e|^2 r,
//               r = de + Lambda e, z' = gamma Phi_d^T r, kappa_d and Phi_d at (q_d, v_d, a_d);
//   slotine_li  Slotine-Li: kappa_r + Phi_r z + K s, s = de + Lambda e, z' = gamma Phi_r^T s,
//               kappa_r and Phi_r the torques M a_r + C(q, v) v_r + g at the state (C by
//               Christoffel symbols), in one recursion (Dynamics::bilinear_terms; for the
//               moments and the rigid body with the payload joint's body regressor,
//               bilinear_parameter_terms), equal to adaptive/tracking.py's two passes
//               2 RNEA(q, u1, a_r) - RNEA(q, u2, a_r), u1 = (v + v_r) / (2 sqrt 2),
//               u2 = (v - v_r) / 2, to rounding.
// with e = q_d - q. A law states its demand, its estimate's rate, and (where it has one) its
// affine form at a constant reference; the loop (loop.hpp) owns the motor, the friction, the
// projection of the estimate and the sampling, the same for every law.
//
// A law is a struct with
//   static constexpr const char* name;                          its LawSettings::kind
//   static bool fits(const LawSettings&, int n, int nz, long nparams);  the sizes agree
//   void configure(const LawSettings&, const LawContext&);
//   static constexpr bool affine_form;  it may be affine; then
//   bool constant;              its demand is c + K x in this run, affine(c, K) gives them
//   void demand(t, x, out);     void grid_demand(t, x, out);  (on the output grid)
//   void rate(t, x, r);         (after demand at the same (t, x))
//   const VectorXd& vd;         q_d's rate at the last demand (the friction's feedforward)
// and is added to `Laws` at the end of this file.
#pragma once

#include <cmath>
#include <stdexcept>
#include <string>

#include "dynamics.hpp"
#include "reference.hpp"
#include "settings.hpp"
#include "terms_table.hpp"

namespace payload_native {

// What a law may use of its run: the arm, the run's own dynamics (thread-safe), the reference.
struct LawContext {
  NativeArm* arm = nullptr;
  Dynamics* plant = nullptr;
  const Reference* ref = nullptr;
  int n = 0, nz = 0;
};

inline bool square(const MatrixXd& m, int n) { return m.rows() == n && m.cols() == n; }

inline bool square(const LawSettings& s, const char* name, int n) {
  return s.has(name) && square(s.matrix(name), n);
}

// The paper's laws: PD with desired gravity compensation and its adaptive form.
struct GravityLaw {
  static constexpr const char* name = "gravity";
  static constexpr bool affine_form = true;
  LawContext c;
  bool adaptive = false, moments = false, constant = false;
  MatrixXd Kp, Kv, phi;  // phi: n x k, the gravity terms at the current t
  double guess = 0.0, ge = 0.0, gs = 0.0;
  VectorXd qd, vd, g0, e;
  double terms_t = std::nan("");
  long terms_held = -1;  // the stretch of rest the terms were computed in (-1: none)
  TermsTable table;      // G0 and Phi along the reference's quintics

  static bool fits(const LawSettings& s, int n, int nz, long) {
    const bool adapt = s.number("adaptive", 0.0) != 0.0;
    const bool four = s.number("moments", 0.0) != 0.0;
    return square(s, "kp", n) && square(s, "kv", n) && (adapt ? nz == (four ? 4 : 1) : nz == 0);
  }

  void configure(const LawSettings& s, const LawContext& context) {
    c = context;
    adaptive = s.number("adaptive", 0.0) != 0.0;
    moments = s.number("moments", 0.0) != 0.0;
    Kp = s.matrix("kp");
    Kv = s.matrix("kv");
    guess = s.number("guess", 0.0);
    ge = s.number("gamma_eps0", 0.0);
    gs = s.number("gamma_sign", 0.0);
    qd.resize(c.n);
    vd = VectorXd::Zero(c.n);
    constant = c.ref->kind == ReferenceKind::set_point;
    if (constant) {  // the gravity terms at the set point, computed once (in Python)
      qd = c.ref->q0;
      phi = s.matrix("phi");
      g0 = s.matrix("g0").col(0);
    } else if (s.number("tabulate", 1.0) != 0.0) {
      tabulate();
    }
  }

  // G0 and Phi at q_d tabulated along the reference (terms_table.hpp)
  void tabulate() {
    VectorXd tv(c.n);
    table.build(c.ref->spans(), c.n, moments ? 4 : 1, [&](double t, VectorXd& v, MatrixXd& M) {
      c.ref->at(t, qd, tv);
      gravity();
      v = g0;
      M = phi;
    });
  }

  // tau = c + K x: PD c = Kp q_d + Phi guess + G0, K = [-Kp, -Kv];
  // adaptive c = Kp q_d + G0, K = [-Kp, -Kv, Phi]
  void affine(VectorXd& offset, MatrixXd& K) const {
    offset = Kp * qd + g0;
    if (!adaptive) offset += phi.col(0) * guess;
    K.resize(c.n, 2 * c.n + c.nz);
    K.leftCols(c.n) = -Kp;
    K.middleCols(c.n, c.n) = -Kv;
    if (adaptive) K.rightCols(c.nz) = phi;
  }

  // q_d, v_d and the gravity terms at t (once per stretch of rest)
  void terms(double t) {
    if (constant || t == terms_t) return;
    const long held = c.ref->held(t);
    if (held < 0 || held != terms_held) {
      c.ref->at(t, qd, vd);
      if (held >= 0 || !table.eval(c.ref->stretch(t), t, g0, phi)) gravity();
    }
    terms_t = t;
    terms_held = held;
  }

  void gravity() {
    if (moments) {  // four columns: from the regressor (the run's own copy: thread-safe)
      const RowMatrix& Y = c.plant->gravity_regressor(qd);
      phi = Y * c.arm->moments_map;
      g0 = Y * c.arm->params;
    } else {  // G0 and Phi_g by two gravity passes (as Y pi and Y P, at a fraction of the cost)
      g0.resize(c.n);
      phi.resize(c.n, 1);
      c.plant->gravity_terms(qd, g0, phi.col(0));
    }
  }

  void demand(double t, const VectorXd& x, VectorXd& out) {
    const int n = c.n;
    terms(t);
    out.noalias() = Kp * (qd - x.head(n));
    out.noalias() += Kv * (vd - x.segment(n, n));
    if (adaptive)
      out.noalias() += phi * x.tail(c.nz);
    else
      out += phi.col(0) * guess;
    out += g0;
  }

  // As demand(), but along a moving reference the gravity compensation G0 + Phi_g m (m the
  // estimate or the guess) from one gravity pass of the arm with that payload, not two (the
  // output grid is denser than the evaluations).
  void grid_demand(double t, const VectorXd& x, VectorXd& out) {
    if (moments || c.ref->held(t) >= 0) {
      demand(t, x, out);
      return;
    }
    const int n = c.n;
    c.ref->at(t, qd, vd);
    terms_t = std::nan("");  // qd, vd now belong to t; G0, Phi_g do not
    terms_held = -1;
    c.plant->gravity_with(qd, adaptive ? x[2 * n] : guess, out);
    out.noalias() += Kp * (qd - x.head(n));
    out.noalias() += Kv * (vd - x.segment(n, n));
  }

  // eq (40): gamma eps0 Phi^T e / (1 + |e|) + gamma (sign) Phi^T de
  void rate(double t, const VectorXd& x, Eigen::Ref<VectorXd> r) {
    const int n = c.n;
    terms(t);
    e = qd - x.head(n);
    const double scale = ge / (1.0 + std::sqrt(e.dot(e)));
    r.noalias() = phi.transpose() * e;
    r *= scale;
    r.noalias() += gs * (phi.transpose() * (vd - x.segment(n, n)));
  }
};

// What both tracking laws share: the reference with its acceleration, the inverse dynamics
// terms kappa and Phi (Phi = Y pmap, Y the joint torque regressor; pmap empty: the mass, from
// RNEA and the payload's force), and the update gamma Phi^T s.
struct TrackingLaw {
  static constexpr bool affine_form = false, constant = false;
  LawContext c;
  MatrixXd Lam, pmap, phi;
  double gamma = 0.0;
  VectorXd qd, vd, ad, kappa, phi_mass, s, e;
  double terms_t = std::nan("");
  long terms_held = -1;
  TermsTable table;  // kappa_d and Phi_d along the reference's quintics (DCAL)

  static bool fits_tracking(const LawSettings& s, int n, int nz, long nparams) {
    if (!square(s, "lam", n) || !square(s, "kv", n)) return false;
    if (!s.has("pmap")) return nz == 1;
    const MatrixXd& p = s.matrix("pmap");
    return p.cols() == nz && p.rows() == nparams;
  }

  void configure_tracking(const LawSettings& settings, const LawContext& context) {
    c = context;
    Lam = settings.matrix("lam");
    gamma = settings.number("gamma", 0.0);
    if (settings.has("pmap")) pmap = settings.matrix("pmap");
    const int n = c.n;
    phi.resize(n, c.nz);
    qd.resize(n);
    vd.resize(n);
    ad = VectorXd::Zero(n);
    kappa.resize(n);
    phi_mass.resize(n);
    s.resize(n);
  }

  // q_d, v_d, a_d at t; true if they changed (once per stretch of rest)
  bool desired(double t) {
    if (t == terms_t) return false;
    const long held = c.ref->held(t);
    terms_t = t;
    if (held >= 0 && held == terms_held) return false;
    terms_held = held;
    c.ref->at(t, qd, vd, &ad);
    return true;
  }

  // kappa (the arm's own RNEA) and Phi (the payload's parameters) at (q, v, a)
  void inverse(const Eigen::Ref<const VectorXd>& q, const Eigen::Ref<const VectorXd>& v,
               const Eigen::Ref<const VectorXd>& a, VectorXd& k, MatrixXd& p) {
    if (pmap.size() == 0) {  // the mass: RNEA and the payload's own backward pass
      c.plant->inverse_terms(q, v, a, k, p.col(0));
      return;
    }
    // moments, rigid: kappa by RNEA, Phi from the regressor's payload columns
    c.plant->inverse_terms(q, v, a, k, phi_mass);
    p.noalias() = c.plant->regressor(q, v, a) * pmap;
  }

  // kappa_d and Phi_d at (q_d, v_d, a_d) of t: from the table along a quintic, else a pass
  void reference_terms(double t) {
    if (!table.eval(c.ref->stretch(t), t, kappa, phi)) inverse(qd, vd, ad, kappa, phi);
  }

  // kappa_d and Phi_d tabulated along the reference (terms_table.hpp)
  void tabulate() {
    VectorXd tq(c.n), tv(c.n), ta(c.n);
    table.build(c.ref->spans(), c.n, c.nz, [&](double t, VectorXd& v, MatrixXd& M) {
      c.ref->at(t, tq, tv, &ta);
      inverse(tq, tv, ta, v, M);
    });
  }

  // gamma Phi^T s, with the s and Phi of the demand just computed at (t, x)
  void rate(double, const VectorXd&, Eigen::Ref<VectorXd> r) const {
    r.noalias() = phi.transpose() * s;
    r *= gamma;
  }
};

struct DcalLaw : TrackingLaw {
  static constexpr const char* name = "dcal";
  MatrixXd Kp, Kv;
  double kn = 0.0;

  static bool fits(const LawSettings& s, int n, int nz, long nparams) {
    return fits_tracking(s, n, nz, nparams) && square(s, "kp", n);
  }

  void configure(const LawSettings& settings, const LawContext& context) {
    configure_tracking(settings, context);
    Kp = settings.matrix("kp");
    Kv = settings.matrix("kv");
    kn = settings.number("kn", 0.0);
    if (settings.number("tabulate", 1.0) != 0.0) tabulate();
  }

  void demand(double t, const VectorXd& x, VectorXd& out) {
    const int n = c.n;
    if (desired(t)) reference_terms(t);  // kappa_d, Phi_d
    e = qd - x.head(n);
    s.noalias() = Lam * e;  // r
    s += vd - x.segment(n, n);
    out = kappa;
    out.noalias() += phi * x.tail(c.nz);
    out.noalias() += Kp * e;
    out.noalias() += Kv * s;
    out += (kn * e.dot(e)) * s;
  }

  void grid_demand(double t, const VectorXd& x, VectorXd& out) { demand(t, x, out); }
};

struct SlotineLiLaw : TrackingLaw {
  static constexpr const char* name = "slotine_li";
  MatrixXd K, y10, pmap_block;  // pmap's rows of the payload joint's ten parameters
  VectorXd de, vr, ar;

  static bool fits(const LawSettings& s, int n, int nz, long nparams) {
    return fits_tracking(s, n, nz, nparams);
  }

  void configure(const LawSettings& settings, const LawContext& context) {
    configure_tracking(settings, context);
    K = settings.matrix("kv");
    if (pmap.size() == 0) return;
    // the payload's parameters act on its joint's body alone (robot/twin.py: parameter_map)
    const long start = 10L * (c.plant->payload_joint() - 1);
    const double outside = pmap.topRows(start).cwiseAbs().sum() +
                           pmap.bottomRows(pmap.rows() - start - 10).cwiseAbs().sum();
    if (outside != 0.0)
      throw std::invalid_argument("slotine_li: the parameters' map reaches beyond the payload "
                                  "joint's body");
    pmap_block = pmap.middleRows(start, 10);
  }

  void demand(double t, const VectorXd& x, VectorXd& out) {
    const int n = c.n;
    desired(t);
    e = qd - x.head(n);
    de = vd - x.segment(n, n);
    s.noalias() = Lam * e;
    vr = vd + s;
    ar = ad;
    ar.noalias() += Lam * de;
    s += de;
    if (pmap.size() == 0) {  // the mass: M a_r + B(v, v_r) + g in one recursion
      c.plant->bilinear_terms(x.head(n), x.segment(n, n), vr, ar, kappa, phi.col(0));
    } else {  // the moments, the rigid body: their regressor in it too
      c.plant->bilinear_parameter_terms(x.head(n), x.segment(n, n), vr, ar, kappa, y10);
      phi.noalias() = y10 * pmap_block;
    }
    out = kappa;
    out.noalias() += phi * x.tail(c.nz);
    out.noalias() += K * s;
  }

  void grid_demand(double t, const VectorXd& x, VectorXd& out) { demand(t, x, out); }
};

// The laws the compiled loop runs: `visit(kind, f)` calls f with a null pointer of the law's
// type (once per run: the loop is then compiled for that law), false if no law is `kind`.
template <class... L>
struct LawList {
  template <class F>
  static bool visit(const std::string& kind, F&& f) {
    return ((kind == L::name ? (f(static_cast<L*>(nullptr)), true) : false) || ...);
  }
  static std::vector<std::string> names() { return {L::name...}; }
};

using Laws = LawList<GravityLaw, DcalLaw, SlotineLiLaw>;

}  // namespace payload_native
