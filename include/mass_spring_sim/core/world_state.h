// The World's mutable data, in one struct (as MuJoCo's mjData beside mjModel): what the World
// steps and operations change, what a state file holds, and what the stages over (Model, data)
// in src/core/stages/ read and write.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

#include "mass_spring_sim/core/integrator.h"
#include "mass_spring_sim/core/stability.h"
#include "mass_spring_sim/core/state.h"
#include "mass_spring_sim/core/unaligned.h"

namespace mass_spring_sim {

// What happened when a step was refused or rolled back.
struct InstabilityReport {
  bool unstable = false;
  std::int64_t step = 0;       // step index at which it was detected
  double time_s = 0.0;
  std::string reason;          // "non-finite position" or "energy growth ..."
};

// The blow-up detector's memory (src/core/stages/blowup.h): the kinetic energy at the last check
// and how many checks in a row it grew, and the total-energy reference taken after the last
// operation.
struct BlowUpState {
  double last_check_energy_j = 0.0;
  int growth_checks = 0;
  bool energy_reference_pending = true;
  double reference_energy_j = 0.0;
  double reference_scale_j = 0.0;
  int instability_events = 0;
};

// The World's mutable data, in one place: everything that decides the next steps besides the
// constant model. save_state writes exactly this and set_state restores it (after checking every
// field), so that a loaded state continues bit for bit like the saved one. Besides the State: the
// settings that operations change, the critical-step estimate (taken at the state of the last
// operation, so it cannot be recomputed from this one), the integrator and its carried fields,
// and the blow-up detector's memory. Not in it: the thread count (results do not depend on it),
// and what the World derives from it (the live springs and triangles, the roll-back point).
struct WorldState {
  State state;
  IntegratorType integrator = IntegratorType::kCentralDifference;
  // Integrator::carried(), each 3 x N: held by the integrator while the World steps, copied
  // here by World::world_state().
  std::vector<Matrix3Xd> carried;
  double time_step_s = 0.0;               // dt [s], > 0
  bool time_step_auto = true;
  double recovery_scale = 1.0;            // in [1/64, 1]
  std::vector<double> stiffness_scale;    // per body, > 0
  std::vector<double> damping_scale;      // per body, >= 0
  double environment_damping_per_s = 0.0;
  double safety_factor = 0.9;
  int projective_iterations = 10;
  StabilityEstimate stability;
  std::vector<Pose3d> obstacle_poses;  // per obstacle (unaligned.h)
  BlowUpState monitor;
};

// The energies the blow-up check sums [J], with the bits of World::diagnostics(): kinetic and
// gravitational, and elastic when asked for (a pass over the springs; 0 otherwise).
struct EnergySums {
  double kinetic_j = 0.0, elastic_j = 0.0, gravitational_j = 0.0;
};

}  // namespace mass_spring_sim
