// The integrators of the closed loop (adaptive/integrators.py), step for step: adaptive
// Dormand-Prince 5(4) with its dense output, steps cut at the saturation's switching points
// and at a sampled reference's samples, the estimate snapped onto its bounds; fixed-step RK4.
#pragma once

#include <string>
#include <vector>

#include "system.hpp"
#include "settings.hpp"

namespace payload_native {

struct Run {
  RowMatrix x;
  long rows = 0;
  RunStatus status = RunStatus::completed;
  std::string message;
  long nsteps = 0, nrej = 0;
};

// Dormand-Prince from x0 over [0, t_end] on the output grid k dt; `use_switch`: cut steps at
// the switching functions' roots; `stops`: times where the reference is not smooth (for a
// sampled loop, its samples: a step lands on each, and loop.sample runs there).
Run dopri5(System& loop, const VectorXd& x0, double t_end, double dt,
           const IntegratorSettings& s, bool use_switch, const std::vector<double>& stops);
// RK4 with s.substeps steps per output interval; a sampled loop's sample before every
// `every`-th step (t = 0 is the caller's).
Run rk4(System& loop, const VectorXd& x0, double t_end, double dt, const IntegratorSettings& s,
        long every = 0);

}  // namespace payload_native
