// Tearing: a stage over (Model, State) that World::step runs after every step when some spring
// has a tear length (scene key tear_strain). A spring stretched beyond it breaks; a triangle
// (for the surface markers) dies with a node or with a torn spring along one of its edges.
#pragma once

#include <vector>

#include "mass_spring_sim/core/model.h"
#include "mass_spring_sim/core/world_state.h"

namespace mass_spring_sim {

// Marks every active spring longer than its tear length as dead in `state` and appends its model
// index to `torn`, in active order. `active_index`: the model index of each active spring.
// Returns whether one broke (the caller then rebuilds what follows the live springs).
bool tear_overstretched(const Model& model, const Springs& active,
                        const std::vector<int>& active_index, State* state,
                        std::vector<int>* torn);

// Removes from `live` (indices into model.triangles) each triangle with a cut vertex or a torn
// edge spring.
void remove_dead_triangles(const Model& model, const State& state, std::vector<int>* live);

}  // namespace mass_spring_sim
