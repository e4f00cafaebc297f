// What the integrators (integrators.cpp) see of a closed loop: a right-hand side x' = f(t, x),
// the switching functions g(t, x) whose roots end a step, a sampled controller's sample, and
// the state's checks (the estimate's projection onto its bounds, the blow-up check). The loop
// of a law (loop.hpp: Loop<Law>) is one; the integrators never know which law runs.
#pragma once

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "settings.hpp"

namespace payload_native {

struct System {
  int n = 0, nz = 0, dim = 0;  // joints, controller states, 2 n + nz
  // the switching functions are affine, d + G x (a constant reference): root finding is exact
  bool constant = false;
  bool sampled = false;  // a sampled controller: sample() at each of its sample times
  VectorXd d;
  MatrixXd G;
  long nfev = 0;
  // the projected estimate's bounds (adaptive/integrators.py: Bounds): the finite ones, with
  // the sign of their switching function x_m - lower, upper - x_m
  double lower = -std::numeric_limits<double>::infinity();
  double upper = std::numeric_limits<double>::infinity();
  std::vector<std::pair<double, double>> bound_rows;  // (bound, sign)

  System() = default;
  System(const System&) = delete;
  System& operator=(const System&) = delete;
  virtual ~System() = default;

  virtual void rhs(double t, const VectorXd& x, Eigen::Ref<VectorXd> dx) = 0;
  virtual void g(double t, const VectorXd& x, VectorXd& out) = 0;
  // a sample at t: the controller reads x and holds a new torque (x's estimate may change)
  virtual void sample(double t, VectorXd& x) = 0;

  void bounds(bool estimating, double lo, double hi) {
    lower = lo;
    upper = hi;
    bound_rows.clear();
    if (!estimating) return;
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

  // the estimate's rate held at a bound it points out of (the projection, on the mass)
  void project(const VectorXd& x, Eigen::Ref<VectorXd> r) const {
    const double mass = x[2 * n];
    if ((r[0] > 0.0 && mass >= upper) || (r[0] < 0.0 && mass <= lower)) r[0] = 0.0;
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
