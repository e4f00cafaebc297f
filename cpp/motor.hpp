// The motor's capacity: the demand clipped to |tau| <= K1 (constant), Korayem's line
// K1 - K2 v, or the current-limited drive (robot/motors.py; adaptive/plant.py's clipper).
#pragma once

#include <algorithm>

#include "settings.hpp"

namespace payload_native {

struct Motor : MotorSettings {
  Motor() = default;
  explicit Motor(const MotorSettings& s) : MotorSettings(s) {}

  void clip(const VectorXd& u, const Eigen::Ref<const VectorXd>& v, VectorXd& out) const {
    const long n = u.size();
    switch (kind) {
      case MotorKind::none:
        out = u;
        return;
      case MotorKind::constant:
        for (long i = 0; i < n; ++i) out[i] = std::min(std::max(u[i], -stall[i]), stall[i]);
        return;
      case MotorKind::line:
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

}  // namespace payload_native
