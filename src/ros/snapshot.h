// What ~state carries, in plain core-free types (Eigen and the core's Diagnostics struct only).
// The generated message mass_spring_sim::State and the core's mass_spring_sim::State
// (world_state.h) share one name, so no translation unit may see both: this header includes
// neither.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "mass_spring_sim/core/diagnostics.h"
#include "mass_spring_sim/core/unaligned.h"

namespace mass_spring_sim {
namespace ros_layer {

// Extra numbers the node measures about itself, copied into the state message.
struct LoopInfo {
  int substeps = 1;
  double outer_step_s = 0.0;
  double real_time_factor = 0.0;
  bool paused = false;
};

struct StateSnapshot {
  std::string frame_id;
  std::vector<std::string> body_names;
  std::vector<int> body_first_node;
  std::vector<int> body_node_count;
  Matrix3Xd x;  // [m], 3 x N
  Matrix3Xd v;  // [m/s], 3 x N
  std::vector<std::uint8_t> pinned, grabbed, alive;  // shape N
  Diagnostics diag;
  int instability_events = 0;
  std::uint64_t state_hash = 0;  // World::state_hash()
  double time_step_s = 0.0;
  double critical_time_step_s = 0.0;
  LoopInfo loop;
};

}  // namespace ros_layer
}  // namespace mass_spring_sim
