// The integrators (integrators.hpp), ported from adaptive/integrators.py.
#include "integrators.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <nanobind/nanobind.h>

namespace nb = nanobind;

namespace payload_native {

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

// Ctrl-C during a run: Python's signal handler only sets a flag while the loop runs without
// the GIL; the loop looks every few thousand steps (in the main thread: elsewhere it is 0).
bool interrupted() {
  nb::gil_scoped_acquire acquire;
  return PyErr_CheckSignals() != 0;
}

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

double first_root(System& loop, double t, double h, const VectorXd& x, const RowMatrix& k,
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

// A run's output grid of n_out rows, the first the start state.
Run started(long n_out, const VectorXd& x0) {
  Run run;
  run.x.resize(n_out, x0.size());
  run.x.row(0) = x0.transpose();
  return run;
}

}  // namespace

Run dopri5(System& loop, const VectorXd& x0, double t_end, double dt,
           const IntegratorSettings& s, bool use_switch, const std::vector<double>& stops) {
  const double rtol = s.rtol, atol = s.atol, max_step = s.max_step, bound = s.bound;
  const long max_steps = s.max_steps;
  const long n_out = static_cast<long>(std::nearbyint(t_end / dt)) + 1;
  const long dim = x0.size();
  Run run = started(n_out, x0);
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
      run.status = RunStatus::interrupted;
      break;
    }
    if (++attempts > max_steps) {
      run.status = RunStatus::out_of_budget;
      run.message = "the step budget (" + std::to_string(max_steps) +
                    " steps) ran out at t = " + format("%.6g", t) + " s";
      break;
    }
    h = std::min(h, t_final - t);
    bool landing = false;
    if (!stops.empty()) {
      while (k_stop < stops.size() && stops[k_stop] <= t + AT_START) ++k_stop;
      if (k_stop < stops.size() && t + h > stops[k_stop]) {
        h_resume = std::max(h_resume, h);
        h = stops[k_stop] - t;
        landing = true;
      } else if (k_stop < stops.size() && t + h == stops[k_stop]) {
        landing = true;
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
        run.status = RunStatus::step_underflow;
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
    t = (landing && loop.sampled) ? stops[k_stop] : t_new;
    x = x_new;
    k.row(0) = k.row(6);
    ++run.nsteps;
    if (landing && loop.sampled) {  // a sample: a new torque held, the estimate's step taken
      loop.sample(t, x);
      loop.rhs(t, x, k.row(0).transpose());
      ++k_stop;
      if (use_switch) {
        loop.g(t, x, g_now);
        mode = signs(g_now);
      }
    }
    if (!loop.sampled && loop.projecting() && loop.snap(x, k(0, 2 * loop.n))) {
      loop.rhs(t, x, k.row(0).transpose());
      if (use_switch) {
        loop.g(t, x, g_now);
        mode = signs(g_now);
      }
    }
    const std::string reason = loop.check(t, x, bound);
    if (!reason.empty()) {
      run.status = RunStatus::diverged;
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

Run rk4(System& loop, const VectorXd& x0, double t_end, double dt,
        const IntegratorSettings& settings, long every) {
  const long substeps = settings.substeps;
  const double bound = settings.bound;
  const long n_out = static_cast<long>(std::nearbyint(t_end / dt)) + 1;
  const long dim = x0.size();
  Run run = started(n_out, x0);
  VectorXd x = x0, k1(dim), k2(dim), k3(dim), k4(dim), s(dim);
  const double h = dt / static_cast<double>(substeps);
  long k_out = 1;
  for (k_out = 1; k_out < n_out; ++k_out) {
    if ((k_out & 255) == 0 && interrupted()) {
      run.status = RunStatus::interrupted;
      break;
    }
    const double t0 = static_cast<double>(k_out - 1) * dt;
    for (long i = 0; i < substeps; ++i) {
      const double t = t0 + static_cast<double>(i) * h;
      const long index = (k_out - 1) * substeps + i;
      if (loop.sampled && every > 0 && index > 0 && index % every == 0) loop.sample(t, x);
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
      run.status = RunStatus::diverged;
      run.message = reason;
      break;
    }
  }
  if (k_out >= n_out) k_out = n_out - 1;
  run.rows = k_out + 1;
  run.nsteps = (run.rows - 1) * substeps;
  return run;
}

}  // namespace payload_native
