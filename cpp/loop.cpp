// The saturated closed loop in compiled code: a port of adaptive/integrators.py,
// adaptive/plant.py and the laws of adaptive/laws.py, step for step, so that both give the
// same motion (the Python loop is the reference; tests/test_native.py holds them together).
//
// The state is x = (q, v, z), z the controller's estimate (empty for PD). The law's torque is
// Kp (q_d - q) + Kv (v_d - v) + Phi(q_d) z + G0(q_d) (Phi z = Phi theta_guess for PD); with a
// constant q_d it is the affine c + K x, and the saturation's switching functions are affine
// too (their roots are found on the dense output's quartic, as in Python).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include "dynamics.hpp"

namespace nb = nanobind;
using Eigen::MatrixXd;
using Eigen::VectorXd;
using payload_native::Dynamics;
using payload_native::JointSpec;
using payload_native::RowMatrix;

namespace {

// ------------------------------------------------------------------ Dormand-Prince tables
constexpr double A21 = 1.0 / 5.0;
constexpr double A31 = 3.0 / 40.0, A32 = 9.0 / 40.0;
constexpr double A41 = 44.0 / 45.0, A42 = -56.0 / 15.0, A43 = 32.0 / 9.0;
constexpr double A51 = 19372.0 / 6561.0, A52 = -25360.0 / 2187.0, A53 = 64448.0 / 6561.0,
                 A54 = -212.0 / 729.0;
constexpr double A61 = 9017.0 / 3168.0, A62 = -355.0 / 33.0, A63 = 46732.0 / 5247.0,
                 A64 = 49.0 / 176.0, A65 = -5103.0 / 18656.0;
constexpr double B[6] = {35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0,
                         11.0 / 84.0};
constexpr double E[7] = {71.0 / 57600.0,   0.0,          -71.0 / 16695.0, 71.0 / 1920.0,
                         -17253.0 / 339200.0, 22.0 / 525.0, -1.0 / 40.0};
constexpr double P[7][4] = {
    {1.0, -8048581381.0 / 2820520608.0, 8663915743.0 / 2820520608.0,
     -12715105075.0 / 11282082432.0},
    {0.0, 0.0, 0.0, 0.0},
    {0.0, 131558114200.0 / 32700410799.0, -68118460800.0 / 10900136933.0,
     87487479700.0 / 32700410799.0},
    {0.0, -1754552775.0 / 470086768.0, 14199869525.0 / 1410260304.0,
     -10690763975.0 / 1880347072.0},
    {0.0, 127303824393.0 / 49829197408.0, -318862633887.0 / 49829197408.0,
     701980252875.0 / 199316789632.0},
    {0.0, -282668133.0 / 205662961.0, 2019193451.0 / 616988883.0,
     -1453857185.0 / 822651844.0},
    {0.0, 40617522.0 / 29380423.0, -110615467.0 / 29380423.0, 69997945.0 / 29380423.0},
};
constexpr double AT_START = 1e-9;  // s: a root this close to a step's start is already made

enum Status { COMPLETED = 0, DIVERGED = 1, STEP_UNDERFLOW = 2, OUT_OF_BUDGET = 3, INTERRUPTED = 4 };

// Ctrl-C during a run: Python's signal handler only sets a flag while the loop runs without
// the GIL; the loop looks every few thousand steps (in the main thread: elsewhere it is 0).
bool interrupted() {
  nb::gil_scoped_acquire acquire;
  return PyErr_CheckSignals() != 0;
}

std::string format(const char* fmt, double a) {
  char buf[64];
  std::snprintf(buf, sizeof buf, fmt, a);
  return buf;
}

// ------------------------------------------------------------------ the arm, as bound
// The compiled twin of a robot.Arm: its dynamics, and the maps from the joint torque
// regressor to the gravity terms (Phi_g = Y P, G0 = Y pi).
struct NativeArm {
  Dynamics dynamics;
  MatrixXd mass_map;     // 10 (njoints - 1) x 1: the payload's shape, per kg
  MatrixXd moments_map;  // 10 (njoints - 1) x 4: per (m, m c) in the payload frame
  VectorXd params;       // 10 (njoints - 1): the arm's own parameters
};

// ------------------------------------------------------------------ references
struct Reference {
  int kind = 0;  // 0 set point, 1 quintic, 2 set points, 3 sampled
  VectorXd q0, qf;
  double duration = 1.0;
  RowMatrix points;
  double dwell = 0.0, move = 1.0;
  VectorXd ts;
  RowMatrix qs, vs;

  static void quintic(const VectorXd& a, const VectorXd& b, double T, double t, VectorXd& qd,
                      VectorXd& vd) {
    const double tau = std::min(std::max(t / T, 0.0), 1.0);
    const double s = tau * tau * tau * (10.0 - 15.0 * tau + 6.0 * tau * tau);
    const double ds = 30.0 * tau * tau * (1.0 - tau) * (1.0 - tau) / T;
    qd = a + s * (b - a);
    vd = ds * (b - a);
  }

  // Which stretch of rest t falls in (the same q_d and v_d, to the bit, for every t in it),
  // or -1 while the reference moves: the gravity terms there are computed once.
  long held(double t) const {
    switch (kind) {
      case 0:
        return 0;
      case 1:
        return t <= 0.0 ? 0 : (t >= duration ? 1 : -1);
      case 2: {
        const double period = move + dwell;
        const long last = static_cast<long>(points.rows()) - 1;
        long k = -1;
        if (t > dwell) k = static_cast<long>(std::floor(std::max(0.0, t - dwell) / period));
        if (k < 0) return 0;
        if (k >= last) return 1;
        const double local = t - dwell - static_cast<double>(k) * period;
        return local >= move ? 2 + k : -1;
      }
      default:
        return t <= ts[0] ? 0 : (t >= ts[ts.size() - 1] ? 1 : -1);
    }
  }

  void at(double t, VectorXd& qd, VectorXd& vd) const {
    switch (kind) {
      case 0:
        qd = q0;
        vd.setZero();
        return;
      case 1:
        quintic(q0, qf, duration, t, qd, vd);
        return;
      case 2: {
        const double period = move + dwell;
        const long last = static_cast<long>(points.rows()) - 1;
        long k = -1;
        if (t > dwell) k = static_cast<long>(std::floor(std::max(0.0, t - dwell) / period));
        if (k < 0 || k >= last) {
          qd = points.row(k < 0 ? 0 : last).transpose();
          vd.setZero();
          return;
        }
        const double local = t - dwell - static_cast<double>(k) * period;
        quintic(points.row(k).transpose(), points.row(k + 1).transpose(), move, local, qd, vd);
        return;
      }
      default: {  // np.interp: linear, held at the ends
        const long n = ts.size();
        if (t <= ts[0]) {
          qd = qs.row(0).transpose();
          vd = vs.row(0).transpose();
        } else if (t >= ts[n - 1]) {
          qd = qs.row(n - 1).transpose();
          vd = vs.row(n - 1).transpose();
        } else {
          const long j = std::upper_bound(ts.data(), ts.data() + n, t) - ts.data() - 1;
          const double w = (t - ts[j]) / (ts[j + 1] - ts[j]);
          for (long i = 0; i < qs.cols(); ++i) {
            qd[i] = (qs(j + 1, i) - qs(j, i)) * w + qs(j, i);
            vd[i] = (vs(j + 1, i) - vs(j, i)) * w + vs(j, i);
          }
        }
      }
    }
  }
};

// ------------------------------------------------------------------ motors
struct Motor {
  int kind = 0;  // 0 none (no saturation), 1 constant, 2 Korayem's line, 3 current-limited
  VectorXd stall, slope;

  void clip(const VectorXd& u, const Eigen::Ref<const VectorXd>& v, VectorXd& out) const {
    const long n = u.size();
    switch (kind) {
      case 0:
        out = u;
        return;
      case 1:
        for (long i = 0; i < n; ++i) out[i] = std::min(std::max(u[i], -stall[i]), stall[i]);
        return;
      case 2:
        for (long i = 0; i < n; ++i) {
          const double shift = slope[i] * v[i];
          out[i] = std::min(std::max(u[i], -stall[i] - shift), stall[i] - shift);
        }
        return;
      default:
        for (long i = 0; i < n; ++i) {
          const double lo = -stall[i] - slope[i] * std::min(v[i], 0.0);
          out[i] = std::min(std::max(u[i], lo), stall[i] - slope[i] * std::max(v[i], 0.0));
        }
    }
  }
};

// ------------------------------------------------------------------ the closed loop
struct Loop {
  NativeArm& arm;
  Dynamics plant;
  Reference ref;
  Motor motor;
  int n, nz, dim;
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
  // work
  VectorXd u, tau, acc, e;
  long nfev = 0;

  Loop(NativeArm& a, int nv, int nz_) : arm(a), plant(a.dynamics), n(nv), nz(nz_) {
    dim = 2 * n + nz;
    u.resize(n);
    tau.resize(n);
    acc.resize(n);
    e.resize(n);
    qd.resize(n);
    vd.resize(n);
  }

  void terms(double t) {
    if (constant || t == terms_t) return;
    const long held = ref.held(t);
    if (held >= 0 && held == terms_held) {
      terms_t = t;
      return;
    }
    ref.at(t, qd, vd);
    if (moments) {  // four columns: from the regressor (the run's own copy: thread-safe)
      const RowMatrix& Y = plant.gravity_regressor(qd);
      phi = Y * arm.moments_map;
      g0 = Y * arm.params;
    } else {  // G0 and Phi_g by two gravity passes (as Y pi and Y P, at a fraction of the cost)
      g0.resize(n);
      phi.resize(n, 1);
      plant.gravity_terms(qd, g0, phi.col(0));
    }
    terms_t = t;
    terms_held = held;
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

  long motor_rows() const {
    if (motor.kind == 0) return 0;
    return limited ? (constant ? 4 * n + static_cast<long>(moving.size()) : 5 * n) : 2 * n;
  }

  void build_switch() {
    // g = (upper - u, u - lower) with the bounds +-K1 - K2 v; the current-limited drive has
    // both lines of each bound and v_i itself (adaptive/plant.py: Plant.switch); then the
    // projected estimate's bounds (adaptive/integrators.py: _with_bounds)
    limited = motor.kind == 3;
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
    if (motor.kind == 0) return;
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

  // the torque demand u at (t, x)
  void demand(double t, const VectorXd& x, VectorXd& out) {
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
    if (constant || moments || ref.held(t) >= 0) {
      demand(t, x, out);
      return;
    }
    ref.at(t, qd, vd);
    terms_t = std::nan("");  // qd, vd now belong to t; G0, Phi_g do not
    plant.gravity_with(qd, adaptive ? x[2 * n] : guess, out);
    out.noalias() += Kp * (qd - x.head(n));
    out.noalias() += Kv * (vd - x.segment(n, n));
  }

  // the estimate's rate (eq 40, projected on the mass)
  void rate(double t, const VectorXd& x, Eigen::Ref<VectorXd> r) {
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
    demand(t, x, u);
    motor.clip(u, x.segment(n, n), tau);
    plant.aba(x.head(n), x.segment(n, n), tau, acc);
    dx.head(n) = x.segment(n, n);
    dx.segment(n, n) = acc;
    if (nz > 0) rate(t, x, dx.tail(nz));
  }

  void g(double t, const VectorXd& x, VectorXd& out) {
    if (constant) {
      out.noalias() = G * x;
      out += d;
      return;
    }
    const long m = motor_rows();
    out.resize(m + static_cast<long>(bound_rows.size()));
    for (std::size_t j = 0; j < bound_rows.size(); ++j)
      out[m + static_cast<long>(j)] = bound_rows[j].second * (x[2 * n] - bound_rows[j].first);
    if (motor.kind == 0) return;
    demand(t, x, u);
    for (int i = 0; i < n; ++i) {
      const double v = x[n + i], line = motor.slope[i] * v;
      out[i] = motor.stall[i] - line - u[i];
      out[n + i] = u[i] + motor.stall[i] + line;
      if (limited) {
        out[2 * n + i] = motor.stall[i] - u[i];
        out[3 * n + i] = u[i] + motor.stall[i];
        out[4 * n + i] = v;
      }
    }
  }

  // the blow-up check (adaptive/simulate.py: _make_check); empty when the state is sane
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

// Root in [0, 1] of c0 + c1 s + ... + c4 s^4 where it changes sign (safeguarded Newton).
double poly_root(double c0, double c1, double c2, double c3, double c4) {
  double a = 0.0, b = 1.0, fa = c0, s = 0.5;
  const double fb = c0 + c1 + c2 + c3 + c4;
  if (fb != fa) s = std::min(std::max(fa / (fa - fb), 0.0), 1.0);
  for (int it = 0; it < 60; ++it) {
    const double f = c0 + s * (c1 + s * (c2 + s * (c3 + s * c4)));
    if (f == 0.0) return s;
    if ((f > 0.0) == (fa > 0.0)) {
      a = s;
      fa = f;
    } else {
      b = s;
    }
    const double df = c1 + s * (2.0 * c2 + s * (3.0 * c3 + s * 4.0 * c4));
    double nxt = df != 0.0 ? s - f / df : 0.5 * (a + b);
    if (!(a < nxt && nxt < b)) nxt = 0.5 * (a + b);
    if (std::abs(nxt - s) < 1e-14) return nxt;
    if (b - a < 1e-14) return b;
    s = nxt;
  }
  return b;
}

double earliest(const std::vector<double>& roots, double h) {
  double later = INFINITY, any = INFINITY;
  for (double r : roots) {
    any = std::min(any, r);
    if (r * h > AT_START) later = std::min(later, r);
  }
  return later < INFINITY ? later : any;
}

void dense(const VectorXd& x, double h, const RowMatrix& k, double sigma, VectorXd& out) {
  double w[7];
  const double s2 = sigma * sigma, s3 = s2 * sigma, s4 = s3 * sigma;
  for (int s = 0; s < 7; ++s) w[s] = P[s][0] * sigma + P[s][1] * s2 + P[s][2] * s3 + P[s][3] * s4;
  out = x;
  for (int s = 0; s < 7; ++s)
    if (w[s] != 0.0) out += (h * w[s]) * k.row(s).transpose();
}

double first_root(Loop& loop, double t, double h, const VectorXd& x, const RowMatrix& k,
                  const VectorXd& g0, const VectorXd& g1) {
  std::vector<double> roots;
  if (loop.constant) {
    for (long i = 0; i < g0.size(); ++i) {
      if ((g0[i] > 0) == (g1[i] > 0)) continue;
      double gk[7];
      for (int s = 0; s < 7; ++s) gk[s] = h * loop.G.row(i).dot(k.row(s));
      double coef[4];
      for (int j = 0; j < 4; ++j) {
        coef[j] = 0.0;
        for (int s = 0; s < 7; ++s) coef[j] += gk[s] * P[s][j];
      }
      roots.push_back(poly_root(g0[i], coef[0], coef[1], coef[2], coef[3]));
    }
    return t + earliest(roots, h) * h;
  }
  VectorXd xc(x.size()), gc;
  for (long i = 0; i < g0.size(); ++i) {
    if ((g0[i] > 0) == (g1[i] > 0)) continue;
    // regula falsi (Illinois) on the dense output
    double a = 0.0, fa = g0[i], b = 1.0, fb = g1[i];
    int side = 0;
    for (int it = 0; it < 60; ++it) {
      const double cc = fb != fa ? (a * fb - b * fa) / (fb - fa) : 0.5 * (a + b);
      dense(x, h, k, cc, xc);
      loop.g(t + cc * h, xc, gc);
      const double fc = gc[i];
      if ((fc > 0) == (fb > 0)) {
        b = cc;
        fb = fc;
        if (side == -1) fa *= 0.5;
        side = -1;
      } else {
        a = cc;
        fa = fc;
        if (side == 1) fb *= 0.5;
        side = 1;
      }
      if (b - a < 1e-12 || fc == 0.0) break;
    }
    roots.push_back(b);
  }
  return t + earliest(roots, h) * h;
}

std::vector<unsigned char> signs(const VectorXd& g) {
  std::vector<unsigned char> m(g.size());
  for (long i = 0; i < g.size(); ++i) m[i] = g[i] > 0;
  return m;
}

struct Run {
  RowMatrix x;
  long rows = 0;
  int status = COMPLETED;
  std::string message;
  long nsteps = 0, nrej = 0;
};

Run dopri5(Loop& loop, const VectorXd& x0, double t_end, double dt, double rtol, double atol,
           double max_step, bool use_switch, long max_steps, double bound,
           const std::vector<double>& stops) {
  const long n_out = static_cast<long>(std::nearbyint(t_end / dt)) + 1;
  const long dim = x0.size();
  Run run;
  run.x.resize(n_out, dim);
  run.x.row(0) = x0.transpose();
  long k_out = 1;
  double t = 0.0;
  const double t_final = static_cast<double>(n_out - 1) * dt;
  RowMatrix k(7, dim);
  VectorXd x = x0, x_new(dim), stage(dim), errv(dim), row(dim);
  loop.rhs(t, x, k.row(0).transpose());
  double h = std::min(std::min(max_step, dt), t_final);
  VectorXd g_now, g_new;
  std::vector<unsigned char> mode, mode_new;
  if (use_switch) {
    loop.g(t, x, g_now);
    mode = signs(g_now);
  }
  double h_resume = 0.0;
  long attempts = 0;
  std::size_t k_stop = 0;  // the next time where f is not smooth in t (a sample of q_d)
  auto kk = [&](int s) { return k.row(s).transpose(); };
  while (t < t_final && k_out < n_out) {
    if ((attempts & 2047) == 2047 && interrupted()) {
      run.status = INTERRUPTED;
      break;
    }
    if (++attempts > max_steps) {
      run.status = OUT_OF_BUDGET;
      run.message = "the step budget (" + std::to_string(max_steps) +
                    " steps) ran out at t = " + format("%.6g", t) + " s";
      break;
    }
    h = std::min(h, t_final - t);
    if (!stops.empty()) {
      while (k_stop < stops.size() && stops[k_stop] <= t + AT_START) ++k_stop;
      if (k_stop < stops.size() && t + h > stops[k_stop]) {
        h_resume = std::max(h_resume, h);
        h = stops[k_stop] - t;
      }
    }
    stage = x + (h * A21) * kk(0);
    loop.rhs(t + 0.2 * h, stage, k.row(1).transpose());
    stage = x + h * (A31 * kk(0) + A32 * kk(1));
    loop.rhs(t + 0.3 * h, stage, k.row(2).transpose());
    stage = x + h * (A41 * kk(0) + A42 * kk(1) + A43 * kk(2));
    loop.rhs(t + 0.8 * h, stage, k.row(3).transpose());
    stage = x + h * (A51 * kk(0) + A52 * kk(1) + A53 * kk(2) + A54 * kk(3));
    loop.rhs(t + (8.0 / 9.0) * h, stage, k.row(4).transpose());
    stage = x + h * (A61 * kk(0) + A62 * kk(1) + A63 * kk(2) + A64 * kk(3) + A65 * kk(4));
    loop.rhs(t + h, stage, k.row(5).transpose());
    x_new = x + h * (B[0] * kk(0) + B[2] * kk(2) + B[3] * kk(3) + B[4] * kk(4) + B[5] * kk(5));
    loop.rhs(t + h, x_new, k.row(6).transpose());
    errv = E[0] * kk(0) + E[2] * kk(2) + E[3] * kk(3) + E[4] * kk(4) + E[5] * kk(5) +
           E[6] * kk(6);
    double err = 0.0;
    bool nan = false;
    for (long i = 0; i < dim; ++i) {
      const double r = std::abs(h * errv[i]) / (atol + rtol * std::abs(x_new[i]));
      if (std::isnan(r)) nan = true;
      err = std::max(err, r);
    }
    if (nan) err = NAN;
    if (!(err <= 1.0)) {
      ++run.nrej;
      const double factor = !std::isfinite(err) ? 0.2 : std::max(0.2, 0.9 * std::pow(err, -0.2));
      h *= factor;
      if (h < 1e-12 * std::max(1.0, t)) {
        run.status = STEP_UNDERFLOW;
        run.message = "step size underflow at t = " + format("%.6g", t) + " s";
        break;
      }
      continue;
    }
    if (use_switch) {
      loop.g(t + h, x_new, g_new);
      mode_new = signs(g_new);
      if (mode_new != mode) {
        const double t_root = first_root(loop, t, h, x, k, g_now, g_new);
        if (AT_START < t_root - t && t_root - t < h * (1.0 - 1e-6)) {
          h_resume = std::max(h_resume, h);
          h = t_root - t;
          continue;
        }
      }
      g_now = g_new;
      mode = mode_new;
    }
    const double t_new = t + h;
    long j = k_out;
    while (j < n_out && static_cast<double>(j) * dt <= t_new + 1e-12) ++j;
    for (long i = k_out; i < j; ++i) {
      dense(x, h, k, (static_cast<double>(i) * dt - t) / h, row);
      run.x.row(i) = row.transpose();
    }
    k_out = j;
    t = t_new;
    x = x_new;
    k.row(0) = k.row(6);
    ++run.nsteps;
    if (loop.projecting() && loop.snap(x, k(0, 2 * loop.n))) {
      loop.rhs(t, x, k.row(0).transpose());
      if (use_switch) {
        loop.g(t, x, g_now);
        mode = signs(g_now);
      }
    }
    const std::string reason = loop.check(t, x, bound);
    if (!reason.empty()) {
      run.status = DIVERGED;
      run.message = reason;
      break;
    }
    const double factor = err == 0.0 ? 10.0 : std::min(10.0, 0.9 * std::pow(err, -0.2));
    h = std::min(max_step, std::max(h * factor, h_resume));
    h_resume = 0.0;
  }
  run.rows = k_out;
  return run;
}

Run rk4(Loop& loop, const VectorXd& x0, double t_end, double dt, long substeps, double bound) {
  const long n_out = static_cast<long>(std::nearbyint(t_end / dt)) + 1;
  const long dim = x0.size();
  Run run;
  run.x.resize(n_out, dim);
  run.x.row(0) = x0.transpose();
  VectorXd x = x0, k1(dim), k2(dim), k3(dim), k4(dim), s(dim);
  const double h = dt / static_cast<double>(substeps);
  long k_out = 1;
  for (k_out = 1; k_out < n_out; ++k_out) {
    if ((k_out & 255) == 0 && interrupted()) {
      run.status = INTERRUPTED;
      break;
    }
    const double t0 = static_cast<double>(k_out - 1) * dt;
    for (long i = 0; i < substeps; ++i) {
      const double t = t0 + static_cast<double>(i) * h;
      loop.rhs(t, x, k1);
      s = x + 0.5 * h * k1;
      loop.rhs(t + 0.5 * h, s, k2);
      s = x + 0.5 * h * k2;
      loop.rhs(t + 0.5 * h, s, k3);
      s = x + h * k3;
      loop.rhs(t + h, s, k4);
      x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
      loop.clip_estimate(x);
    }
    run.x.row(k_out) = x.transpose();
    const std::string reason = loop.check(static_cast<double>(k_out) * dt, x, bound);
    if (!reason.empty()) {
      run.status = DIVERGED;
      run.message = reason;
      break;
    }
  }
  if (k_out >= n_out) k_out = n_out - 1;
  run.rows = k_out + 1;
  run.nsteps = (run.rows - 1) * substeps;
  return run;
}

NativeArm* make_arm(const std::vector<int>& parents, const std::vector<std::string>& types,
                    const RowMatrix& axes, const RowMatrix& placements,
                    const RowMatrix& inertias, const VectorXd& armature,
                    const Eigen::Vector3d& gravity, int payload_joint, const VectorXd& unit,
                    const MatrixXd& mass_map, const MatrixXd& moments_map,
                    const VectorXd& params) {
  const std::size_t nj = parents.size();
  if (types.size() != nj || static_cast<std::size_t>(axes.rows()) != nj ||
      static_cast<std::size_t>(placements.rows()) != nj ||
      static_cast<std::size_t>(inertias.rows()) != nj || axes.cols() != 3 ||
      placements.cols() != 12 || inertias.cols() != 13)
    throw std::invalid_argument(
        "one row per joint: axes (3), placements (rotation 9, translation 3), inertias "
        "(mass, lever 3, inertia 9)");
  if (unit.size() != 13) throw std::invalid_argument("unit payload: mass, lever 3, inertia 9");
  JointSpec one;
  one.mass = unit[0];
  one.lever = unit.segment(1, 3);
  for (int r = 0; r < 3; ++r)
    for (int col = 0; col < 3; ++col) one.inertia(r, col) = unit[4 + 3 * r + col];
  std::vector<JointSpec> joints(nj);
  for (std::size_t i = 0; i < nj; ++i) {
    JointSpec& j = joints[i];
    j.parent = parents[i];
    j.type = types[i];
    j.axis = axes.row(i).transpose();
    for (int r = 0; r < 3; ++r)
      for (int col = 0; col < 3; ++col) {
        j.rotation(r, col) = placements(i, 3 * r + col);
        j.inertia(r, col) = inertias(i, 4 + 3 * r + col);
      }
    j.translation = placements.row(i).segment(9, 3).transpose();
    j.mass = inertias(i, 0);
    j.lever = inertias.row(i).segment(1, 3).transpose();
  }
  const long np = 10 * static_cast<long>(nj);
  if (mass_map.rows() != np || mass_map.cols() != 1 || moments_map.rows() != np ||
      moments_map.cols() != 4 || params.size() != np)
    throw std::invalid_argument("the gravity maps must have 10 rows per joint");
  return new NativeArm{Dynamics(joints, armature, gravity, payload_joint, one), mass_map,
                       moments_map, params};
}

nb::tuple simulate(NativeArm& arm, const VectorXd& payload_inertia, bool adaptive,
                   const MatrixXd& kp, const MatrixXd& kv, double guess, double ge, double gs,
                   double lower, double upper, bool moments, int ref_kind, const VectorXd& q0,
                   const VectorXd& qf, double ref_duration, const RowMatrix& points,
                   double dwell, double move, const VectorXd& ts, const RowMatrix& qs,
                   const RowMatrix& vs, const MatrixXd& phi_c, const VectorXd& g0_c,
                   int motor_kind, const VectorXd& stall, const VectorXd& slope,
                   const VectorXd& x0, double t_end, double dt, int method, double rtol,
                   double atol, double max_step, long max_steps, long substeps, double bound) {
  const int n = arm.dynamics.nv();
  const int nz = static_cast<int>(x0.size()) - 2 * n;
  if (nz < 0 || kp.rows() != n || kp.cols() != n || kv.rows() != n || kv.cols() != n ||
      (adaptive && nz != (moments ? 4 : 1)) || (!adaptive && nz != 0))
    throw std::invalid_argument("state, gains and law do not fit the arm");
  if (payload_inertia.size() != 13)
    throw std::invalid_argument("payload inertia: mass, lever 3, inertia 9");
  Loop loop(arm, n, nz);
  {
    Eigen::Matrix3d I;
    for (int r = 0; r < 3; ++r)
      for (int col = 0; col < 3; ++col) I(r, col) = payload_inertia[4 + 3 * r + col];
    loop.plant.set_payload_inertia(payload_inertia[0], payload_inertia.segment(1, 3), I);
  }
  loop.adaptive = adaptive;
  loop.Kp = kp;
  loop.Kv = kv;
  loop.guess = guess;
  loop.ge = ge;
  loop.gs = gs;
  loop.lower = lower;
  loop.upper = upper;
  loop.moments = moments;
  loop.ref.kind = ref_kind;
  loop.ref.q0 = q0;
  loop.ref.qf = qf;
  loop.ref.duration = ref_duration;
  loop.ref.points = points;
  loop.ref.dwell = dwell;
  loop.ref.move = move;
  loop.ref.ts = ts;
  loop.ref.qs = qs;
  loop.ref.vs = vs;
  loop.motor.kind = motor_kind;
  loop.motor.stall = stall;
  loop.motor.slope = slope;
  loop.constant = ref_kind == 0;
  if (loop.constant) {
    loop.qd = q0;
    loop.vd.setZero();
    loop.phi = phi_c;
    loop.g0 = g0_c;
    loop.build_affine();
  }
  loop.build_projection();
  const bool use_switch = motor_kind != 0 || loop.projecting();
  if (use_switch) loop.build_switch();
  Run run;
  RowMatrix x, demand;
  {
    nb::gil_scoped_release release;
    std::vector<double> stops;  // a sampled reference's inner samples, within the run
    const double t_last = std::nearbyint(t_end / dt) * dt;
    if (ref_kind == 3)
      for (long i = 1; i + 1 < ts.size(); ++i)
        if (ts[i] > 0.0 && ts[i] < t_last) stops.push_back(ts[i]);
    run = method == 0 ? dopri5(loop, x0, t_end, dt, rtol, atol, max_step, use_switch,
                               max_steps, bound, stops)
                      : rk4(loop, x0, t_end, dt, substeps, bound);
    // the demand on the output grid, from the form that was integrated
    if (run.status == INTERRUPTED) run.rows = 0;
    x = run.x.topRows(run.rows);
    demand.resize(run.rows, n);
    VectorXd xi(x.cols()), ui(n);
    for (long i = 0; i < run.rows; ++i) {
      xi = x.row(i).transpose();
      loop.grid_demand(static_cast<double>(i) * dt, xi, ui);
      demand.row(i) = ui.transpose();
    }
  }
  if (run.status == INTERRUPTED) throw nb::python_error();  // the KeyboardInterrupt
  return nb::make_tuple(x, demand, run.status, run.message, loop.nfev, run.nsteps, run.nrej);
}

}  // namespace

// Seconds per call of `call` (which returns a number, so that the loop is kept), over
// `repeats` calls in a tight loop (the benchmarks' floors).
template <typename F>
double seconds_per_call(long repeats, F&& call) {
  double sink = 0.0;
  const auto start = std::chrono::steady_clock::now();
  for (long i = 0; i < repeats; ++i) sink += call();
  const std::chrono::duration<double> took = std::chrono::steady_clock::now() - start;
  if (sink == 12345.6789) std::printf(" ");  // keep the loop
  return took.count() / static_cast<double>(std::max(repeats, 1L));
}

NB_MODULE(_native, m) {
  m.doc() = "The saturated closed loop, compiled (adaptive.native is its Python side).";
  m.attr("INTERFACE") = 4;  // adaptive.native.INTERFACE: raise both when the interface changes
  nb::class_<NativeArm>(m, "NativeArm")
      .def_prop_ro("nv", [](const NativeArm& a) { return a.dynamics.nv(); })
      .def(
          "aba",
          [](NativeArm& a, const VectorXd& q, const VectorXd& v, const VectorXd& tau) {
            VectorXd out(a.dynamics.nv());
            a.dynamics.aba(q, v, tau, out);
            return out;
          },
          "Accelerations of the arm as built (its own model, without a payload); not "
          "thread-safe (one Data per arm): the loop itself uses its own copy.")
      .def(
          "aba_seconds",
          [](NativeArm& a, const VectorXd& q, const VectorXd& v, const VectorXd& tau,
             long repeats) {
            Dynamics d(a.dynamics);
            VectorXd out(d.nv());
            return seconds_per_call(repeats, [&] {
              d.aba(q, v, tau, out);
              return out[0];
            });
          },
          "Seconds per ABA call in compiled code (the floor of one evaluation; benchmarks).")
      .def(
          "gravity_terms",
          [](NativeArm& a, const VectorXd& q) {
            VectorXd g0(a.dynamics.nv()), phi(a.dynamics.nv());
            a.dynamics.gravity_terms(q, g0, phi);
            return nb::make_tuple(phi, g0);
          },
          "(Phi_g(q), G0(q)) as the loop computes them along a moving reference (one gravity "
          "pass and the payload's backward pass); not thread-safe.")
      .def(
          "gravity",
          [](NativeArm& a, const VectorXd& q, double mass) {
            VectorXd out(a.dynamics.nv());
            a.dynamics.gravity_with(q, mass, out);
            return out;
          },
          "G0(q) + Phi_g(q) m in one gravity pass, as the loop computes the demand on its "
          "output grid; not thread-safe.")
      .def(
          "frame_positions",
          [](const NativeArm& a, const RowMatrix& qs, int joint, const Eigen::Matrix3d& R,
             const Eigen::Vector3d& p) {
            RowMatrix out;
            {
              nb::gil_scoped_release release;
              out = a.dynamics.frame_positions(qs, joint, R, p);
            }
            return out;
          },
          "Positions (N, 3) in the world frame of the frame on `joint` at (R, p), at the "
          "configurations qs (N, nq): forward kinematics in compiled code; thread-safe.")
      .def(
          "gravity_seconds",
          [](NativeArm& a, const VectorXd& q, long repeats, bool terms) {
            Dynamics d(a.dynamics);
            VectorXd g0(d.nv()), phi(d.nv());
            return seconds_per_call(repeats, [&] {
              if (terms)
                d.gravity_terms(q, g0, phi);
              else
                d.gravity_with(q, 1.5, g0);
              return g0[0];
            });
          },
          "Seconds per evaluation of the gravity terms (terms=True: G0 and Phi_g, as at each "
          "evaluation along a moving reference; False: G0 + Phi_g m, as at each output "
          "sample) in compiled code (benchmarks).");
  m.def(
      "first_limit_violation",
      [](const RowMatrix& q, const RowMatrix& v, const VectorXd& lower, const VectorXd& upper,
         const VectorXd& vmax, double tol) {
        // payload/limits.py: the first sample with a joint out of its range or over its speed
        // (a position before a speed in that sample, the first joint of each), or row -1
        const long n = q.cols();
        if (v.rows() != q.rows() || v.cols() != n || lower.size() != n || upper.size() != n ||
            vmax.size() != n)
          throw std::invalid_argument("q, v (N x n) and the limits (n) do not fit");
        for (long k = 0; k < q.rows(); ++k) {
          long speed = -1;
          for (long i = 0; i < n; ++i) {
            const double x = q(k, i);
            if (x < lower[i] - tol || x > upper[i] + tol) return nb::make_tuple(k, i, false);
            if (speed < 0 && std::abs(v(k, i)) > vmax[i] + tol) speed = i;
          }
          if (speed >= 0) return nb::make_tuple(k, speed, true);
        }
        return nb::make_tuple(-1L, -1L, false);
      },
      "(row, joint, is_speed) of the first sample out of the limits, row -1 if none.");
  m.def("make_arm", &make_arm, nb::rv_policy::take_ownership);
  m.def("simulate", &simulate);
}
