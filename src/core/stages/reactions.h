// Reactions: what the body puts on a group of its nodes (pins, a grab, an attached instrument),
// read from (Model, State) after a step; nothing changes.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "mass_spring_sim/core/forces.h"
#include "mass_spring_sim/core/model.h"
#include "mass_spring_sim/core/world_state.h"

namespace mass_spring_sim {

struct GroupLoad {
  Eigen::Vector3d force = Eigen::Vector3d::Zero();     // sum of (f_springs + m g) [N]
  Eigen::Vector3d moment = Eigen::Vector3d::Zero();    // about the centroid [N m]
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();  // of the group's positions [m]
};

// The load on `group` (global node indices, sorted, no repeats, not empty): for each node the
// forces of its `active` springs (Eqs. 1-2 at the current positions and velocities, through
// `incidence`) plus its weight. A cloth hanging at rest loads its pins with exactly its weight.
GroupLoad group_load(const Model& model, const Springs& active, const SpringIncidence& incidence,
                     const State& state, const std::vector<int>& group);

}  // namespace mass_spring_sim
