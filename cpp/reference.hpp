// The desired motion q_d(t), v_d(t) (adaptive/trajectory.py): a set point, a quintic, set
// points joined by quintics, or samples (linear between them, as np.interp); with a_d(t)
// where a law asks for it (the tracking laws).
#pragma once

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

#include "settings.hpp"

namespace payload_native {

struct Reference : ReferenceSettings {
  Reference() = default;
  explicit Reference(const ReferenceSettings& s) : ReferenceSettings(s) {}

  static void quintic(const VectorXd& a, const VectorXd& b, double T, double t, VectorXd& qd,
                      VectorXd& vd, VectorXd* ad = nullptr) {
    const double tau = std::min(std::max(t / T, 0.0), 1.0);
    const double s = tau * tau * tau * (10.0 - 15.0 * tau + 6.0 * tau * tau);
    const double ds = 30.0 * tau * tau * (1.0 - tau) * (1.0 - tau) / T;
    qd = a + s * (b - a);
    vd = ds * (b - a);
    if (ad) *ad = (60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / (T * T)) * (b - a);
  }

  // Which stretch of rest t falls in (the same q_d and v_d, to the bit, for every t in it),
  // or -1 while the reference moves: the gravity terms there are computed once.
  long held(double t) const {
    switch (kind) {
      case ReferenceKind::set_point:
        return 0;
      case ReferenceKind::quintic:
        return t <= 0.0 ? 0 : (t >= duration ? 1 : -1);
      case ReferenceKind::set_points: {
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

  // The stretches where the reference moves by a quintic, (start, end), in order: the spans
  // a law's terms are tabulated over (terms_table.hpp); none for a set point or samples.
  std::vector<std::pair<double, double>> spans() const {
    std::vector<std::pair<double, double>> out;
    if (kind == ReferenceKind::quintic) out.emplace_back(0.0, duration);
    if (kind == ReferenceKind::set_points) {
      const double period = move + dwell;
      for (long k = 0; k + 1 < static_cast<long>(points.rows()); ++k) {
        const double start = dwell + static_cast<double>(k) * period;
        out.emplace_back(start, start + move);
      }
    }
    return out;
  }

  // Which of spans() t falls in, or -1 (at rest, or not a quintic).
  long stretch(double t) const {
    if (kind == ReferenceKind::quintic) return t > 0.0 && t < duration ? 0 : -1;
    if (kind != ReferenceKind::set_points || held(t) >= 0) return -1;
    return static_cast<long>(std::floor(std::max(0.0, t - dwell) / (move + dwell)));
  }

  void at(double t, VectorXd& qd, VectorXd& vd, VectorXd* ad = nullptr) const {
    if (ad && (kind == ReferenceKind::set_point || held(t) >= 0)) ad->setZero(qd.size());
    switch (kind) {
      case ReferenceKind::set_point:
        qd = q0;
        vd.setZero();
        return;
      case ReferenceKind::quintic:
        quintic(q0, qf, duration, t, qd, vd, ad);
        return;
      case ReferenceKind::set_points: {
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
        quintic(points.row(k).transpose(), points.row(k + 1).transpose(), move, local, qd, vd,
                ad);
        return;
      }
      default: {  // np.interp: linear, held at the ends
        const long n = ts.size();
        const bool acc = ad && accs.rows() == n;
        if (t <= ts[0] || t >= ts[n - 1]) {
          const long j = t <= ts[0] ? 0 : n - 1;
          qd = qs.row(j).transpose();
          vd = vs.row(j).transpose();
          if (acc) *ad = accs.row(j).transpose();
        } else {
          const long j = std::upper_bound(ts.data(), ts.data() + n, t) - ts.data() - 1;
          const double w = (t - ts[j]) / (ts[j + 1] - ts[j]);
          for (long i = 0; i < qs.cols(); ++i) {
            qd[i] = (qs(j + 1, i) - qs(j, i)) * w + qs(j, i);
            vd[i] = (vs(j + 1, i) - vs(j, i)) * w + vs(j, i);
            if (acc) (*ad)[i] = (accs(j + 1, i) - accs(j, i)) * w + accs(j, i);
          }
        }
      }
    }
  }
};

}  // namespace payload_native
