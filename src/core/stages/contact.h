// Contact with the scene's obstacles (planes, spheres, capsules at their current poses): a stage
// over (Model, State) that World::step runs after every step when the scene has obstacles.
// Each free node found inside an obstacle is put back on its surface along the outward normal,
// and its velocity into the obstacle is removed (inelastic, frictionless, per node).
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "mass_spring_sim/core/model.h"
#include "mass_spring_sim/core/state.h"
#include "mass_spring_sim/core/unaligned.h"

namespace mass_spring_sim {

// `poses`: one per obstacle, applied to its scene shape; `fixed`: shape N, 1 for a prescribed
// node (left where it is held).
void apply_obstacle_contact(const Model& model, const std::vector<Pose3d>& poses,
                            const std::vector<std::uint8_t>& fixed, State* state);

}  // namespace mass_spring_sim
