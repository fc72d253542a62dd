// The World's mutable data, in one struct (as MuJoCo's mjData beside mjModel): what the World
// steps and operations change, what a state file holds, and what the stages over (Model, data)
// in src/core/stages/ read and write. Below it the State inside it, and at the end the state
// files that hold it.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "mass_spring_sim/core/checks.h"
#include "mass_spring_sim/core/model.h"
#include "mass_spring_sim/core/settings.h"
#include "mass_spring_sim/core/unaligned.h"

namespace mass_spring_sim {

class World;  // world.h

// The mutable state of a world (like MuJoCo's mjData): positions, velocities, time, and the
// per-node flags that interaction changes (pinned, alive). Shapes: N nodes, S springs.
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

// The critical-step estimate (Eq. 9) of src/core/stability.h: World::stability(), and held in
// the WorldState.
struct StabilityEstimate {
  double omega_max_rad_per_s = 0.0;  // upper bound on the highest angular eigenfrequency
  double damping_ratio = 0.0;        // xi used in the correction (upper bound for the top mode)
  double critical_time_step_s = 0.0; // +inf when no spring limits the step
};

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

// State files (~save_state / ~load_state, World::world_state / World::set_state): the exact
// bits of a WorldState, so that a loaded state steps on bit for bit like the saved one.
//
// Binary, in the machine's byte order (a file from a machine of the other order is refused):
//   "MSSSTATE" | uint32 version (1) | uint32 byte-order tag 0x01020304 | uint64 scene fingerprint
//   (model_fingerprint) | int32 nodes N, springs S, bodies B, obstacles O | int32 integrator |
//   int32 carried fields F | then the WorldState field by field: doubles as their 8 bytes,
//   matrices 3 x N column by column, flags one byte each | uint64 FNV-1a checksum of all bytes
//   before it.
// The size follows from the header, so a file is checked against it before it is read whole.
// A file saved for another scene (another fingerprint) is refused, naming both scenes' sizes.

constexpr unsigned kStateFileVersion = 1;

// The size of the largest valid state file of `model` [bytes] (a reader's limit).
std::size_t max_state_file_bytes(const Model& model);

// The bytes of the world's state.
std::string encode_state(const World& world);
// Decodes bytes written by encode_state for `model`; errors name what is wrong (not a state
// file, version, byte order, another scene, truncated, checksum, a safety factor outside the
// range of check_safety_factor in checks.h). The other values are checked by set_state.
Status decode_state(const Model& model, const std::string& bytes, WorldState* out);

// Writes the world's state to `path` (through a temporary file in the same directory, renamed
// over it, so that a reader never sees half a file).
Status save_state_file(const World& world, const std::string& path);
// Reads `path` and restores it with World::set_state; nothing changes on error, and the
// message starts with "state file '<path>': ".
Status load_state_file(World& world, const std::string& path);

}  // namespace mass_spring_sim
