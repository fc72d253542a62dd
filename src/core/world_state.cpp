// World's save and load (world.h, world_state.h): the data as it is, and restoring it after
// check_world_state (checks.h) passed.
#include "mass_spring_sim/core/world.h"

#include "mass_spring_sim/core/checks.h"
#include "stages/tearing.h"

namespace mass_spring_sim {

WorldState World::world_state() const {
  WorldState w = d_;
  w.carried = integrator_->carried();
  return w;
}

Status World::set_state(const WorldState& w) {
  // Validate everything; nothing changes until it all passed.
  if (Status st = check_world_state(model_, w); !st) return st;
  // --- apply: the restored estimate and dt, no restart (x_prev is part of the state) ---
  if (integrator_->type() != w.integrator) integrator_ = make_integrator(w.integrator);
  d_ = w;
  d_.carried.clear();  // the integrator holds them
  torn_.clear();
  contact_loads_.clear();
  contact_nodes_.clear();
  instability_ = InstabilityReport{};
  live_triangles_.clear();
  for (std::size_t t = 0; t < model_.triangles.size(); ++t) {
    live_triangles_.push_back(static_cast<int>(t));
  }
  rebuild_active_springs();
  remove_dead_triangles(model_, d_.state, &live_triangles_);
  rebuild_fixed_nodes();
  integrator_->prepare(model_, active_, step_params(), d_.state, scratch_);
  integrator_->set_carried(w.carried);
  take_snapshot();
  return Status::success();
}

}  // namespace mass_spring_sim
