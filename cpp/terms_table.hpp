// A law's terms along its reference (DCAL's kappa_d and Phi_d, the paper's laws' G0 and Phi at
// q_d): functions of t alone, analytic over each stretch where the reference moves by a
// quintic, so they are tabulated once per run as piecewise Chebyshev series and read from the
// series (a few hundred multiply-adds) instead of an inverse dynamics pass at each distinct
// time of the integrator's stages.
//
// A stretch is cut into 2^k equal pieces, k the least (at most MAX_LEVEL) for which every
// piece's series of degree DEGREE (interpolating the terms at its Chebyshev nodes) has its last
// two coefficients, and its value at CHECKS points between the nodes, within TOLERANCE of each
// term's scale (its largest magnitude on the stretch's nodes, at least a thousandth of the
// largest term's: a term that is zero but for rounding is held to that);
// a stretch that needs more is left to the direct pass, as is a reference that is not a
// quintic (samples are linear between them: their terms are not smooth). The series then
// agree with the direct pass to rounding: measured on UR5's 1.5 s quintic, 4 pieces (152
// passes with the coarser levels and the checks) and within 3e-15 of the scale, where the
// integrator's stages ask for the terms at about 4800 distinct times.
//
// The terms are a vector of n and a matrix of n x k (a law's kappa and Phi, or G0 and Phi),
// tabulated together as one column per entry (the matrix by columns).
#pragma once

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

#include "settings.hpp"

namespace payload_native {

struct TermsTable {
  static constexpr int DEGREE = 19;
  static constexpr int NODES = DEGREE + 1;
  static constexpr int MAX_LEVEL = 5;
  static constexpr int CHECKS = 3;
  static constexpr double TOLERANCE = 1e-13;
  static constexpr double CHECK_AT[CHECKS] = {-0.7713, 0.1379, 0.6211};

  struct Stretch {
    double t0 = 0.0, t1 = 0.0;
    long pieces = 0;  // 0: not tabulated (the direct pass)
    RowMatrix coef;   // pieces * NODES rows, one column per term
  };
  std::vector<Stretch> stretches;  // in the reference's order (Reference::stretch)
  long passes = 0;                 // the direct passes the tables took
  mutable Eigen::Matrix<double, NODES, 1> basis;
  long rows = 0, cols = 0;   // the terms' sizes: v of rows, M of rows x cols
  mutable VectorXd packed;  // the terms at one t, as tabulated

  // Tabulate f(t, v, M) (the terms at t: v of n, M of n x k) over each span (t0, t1).
  template <class F>
  void build(const std::vector<std::pair<double, double>>& spans, int n, long k, F&& f) {
    stretches.clear();
    passes = 0;
    rows = n;
    cols = k;
    packed.resize(n * (1 + k));
    VectorXd v(n);
    MatrixXd M(n, k);
    auto terms = [&](double t, VectorXd& out) {
      f(t, v, M);
      out.head(n) = v;
      out.tail(n * k) = M.reshaped();
    };
    for (const auto& [t0, t1] : spans) stretches.push_back(tabulate(t0, t1, packed.size(), terms));
  }

  // The terms at t in stretch `index` (Reference::stretch) into v and M; false where not
  // tabulated.
  bool eval(long index, double t, VectorXd& v, MatrixXd& M) const {
    if (index < 0 || index >= static_cast<long>(stretches.size())) return false;
    const Stretch& s = stretches[static_cast<std::size_t>(index)];
    if (s.pieces == 0) return false;
    const double h = (s.t1 - s.t0) / static_cast<double>(s.pieces);
    const long p = std::min(std::max(static_cast<long>((t - s.t0) / h), 0L), s.pieces - 1);
    const double a = s.t0 + static_cast<double>(p) * h;
    eval_piece(s, p, 2.0 * (t - a) / h - 1.0, packed);
    v = packed.head(rows);
    M.resize(rows, cols);
    M.reshaped() = packed.tail(rows * cols);
    return true;
  }

 private:
  void chebyshev(double x) const {
    basis[0] = 1.0;
    basis[1] = x;
    for (int k = 1; k < DEGREE; ++k) basis[k + 1] = 2.0 * x * basis[k] - basis[k - 1];
  }

  template <class F>
  Stretch tabulate(double t0, double t1, long m, F& f) {
    Stretch s;
    s.t0 = t0;
    s.t1 = t1;
    if (!(t1 > t0)) return s;
    VectorXd out(m);
    for (int level = 0; level <= MAX_LEVEL; ++level) {
      const long pieces = 1L << level;
      const double h = (t1 - t0) / static_cast<double>(pieces);
      RowMatrix values(pieces * NODES, m);
      for (long p = 0; p < pieces; ++p)
        for (int j = 0; j < NODES; ++j) {
          const double x = std::cos(M_PI * (j + 0.5) / NODES);
          f(t0 + (static_cast<double>(p) + 0.5 * (x + 1.0)) * h, out);
          values.row(p * NODES + j) = out.transpose();
        }
      passes += pieces * NODES;
      VectorXd scale = values.cwiseAbs().colwise().maxCoeff().transpose();
      scale = scale.cwiseMax(1e-3 * scale.maxCoeff()).cwiseMax(1e-300);
      s.coef.resize(pieces * NODES, m);
      for (long p = 0; p < pieces; ++p) s.coef.middleRows(p * NODES, NODES) = series(values, p);
      s.pieces = pieces;
      if (converged(s, scale, f, out)) return s;
    }
    s.pieces = 0;
    s.coef.resize(0, 0);
    return s;
  }

  // The coefficients of piece p's interpolant at its nodes (the discrete cosine transform).
  static RowMatrix series(const RowMatrix& values, long p) {
    RowMatrix c = RowMatrix::Zero(NODES, values.cols());
    for (int k = 0; k < NODES; ++k) {
      for (int j = 0; j < NODES; ++j)
        c.row(k) += std::cos(M_PI * k * (j + 0.5) / NODES) * values.row(p * NODES + j);
      c.row(k) *= (k == 0 ? 1.0 : 2.0) / NODES;
    }
    return c;
  }

  template <class F>
  bool converged(const Stretch& s, const VectorXd& scale, F& f, VectorXd& out) {
    const VectorXd bound = TOLERANCE * scale;
    const double h = (s.t1 - s.t0) / static_cast<double>(s.pieces);
    VectorXd got(out.size());
    for (long p = 0; p < s.pieces; ++p) {
      const auto c = s.coef.middleRows(p * NODES, NODES);
      for (int k = DEGREE - 1; k <= DEGREE; ++k)
        if ((c.row(k).transpose().cwiseAbs().array() > bound.array()).any()) return false;
      for (double x : CHECK_AT) {
        const double t = s.t0 + (static_cast<double>(p) + 0.5 * (x + 1.0)) * h;
        f(t, out);
        ++passes;
        eval_piece(s, p, x, got);
        if (((got - out).cwiseAbs().array() > bound.array()).any()) return false;
      }
    }
    return true;
  }

  void eval_piece(const Stretch& s, long p, double x, VectorXd& out) const {
    chebyshev(x);
    out.noalias() = s.coef.middleRows(p * NODES, NODES).transpose() * basis;
  }
};

}  // namespace payload_native
