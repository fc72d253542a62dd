// The mutable state of a world (like MuJoCo's mjData): positions, velocities, time, and the
// per-node flags that interaction changes (pinned, alive). Shapes: N nodes, S springs.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "mass_spring_sim/core/unaligned.h"

namespace mass_spring_sim {

struct State {
  Matrix3Xd x;       // u_t: positions at time `time` [m], 3 x N
  Matrix3Xd x_prev;  // u_{t-dt}: positions one step earlier [m], 3 x N (Eq. 6 at start)
  // Velocities at time `time` [m/s], 3 x N: the second-order backward difference
  // (3 u_t - 4 u_{t-dt} + u_{t-2dt}) / (2 dt), exact for motion quadratic in t (a free body
  // under gravity). They are reported, and used to restart the scheme when dt changes.
  Matrix3Xd v;
  double time_s = 0.0;
  std::int64_t step = 0;
  std::vector<std::uint8_t> pinned;        // shape N: 1 = held at `target`
  std::vector<std::uint8_t> alive;         // shape N: 0 = cut off the model
  std::vector<std::uint8_t> spring_alive;  // shape S: 0 = removed by a cut
  std::vector<std::uint8_t> grabbed;       // shape N: 1 = follows `target` (prescribed motion)
  Matrix3Xd target;  // where a pinned or grabbed node is held [m], 3 x N
};

}  // namespace mass_spring_sim
