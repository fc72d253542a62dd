// A world: the constant model, the mutable state and the operations that interaction performs on
// them. The only place where the simulation changes.
//
// Threading: a World is not thread-safe. The ROS node calls it from one thread only (callbacks
// are served by a single-threaded spinner between steps), so operations always fall between
// steps and the hot loop needs no lock.
//
// Every operation validates first and changes nothing when it fails; the returned Status names
// the body, the index or the value that was wrong.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "mass_spring_sim/core/checks.h"
#include "mass_spring_sim/core/diagnostics.h"
#include "mass_spring_sim/core/integrator.h"
#include "mass_spring_sim/core/model.h"
#include "mass_spring_sim/core/unaligned.h"
#include "mass_spring_sim/core/world_state.h"

namespace mass_spring_sim {

// The load of a body's contact on an obstacle (World::contact_load).
struct ContactLoad {
  Eigen::Vector3d force = Eigen::Vector3d::Zero();   // [N], on the obstacle
  Eigen::Vector3d moment = Eigen::Vector3d::Zero();  // [N m], about the obstacle pose's origin
  int nodes = 0;                                     // nodes in contact
  int triangles = 0;  // with the obstacle's surface: triangles in contact (beside the nodes)
};

class BlowUpMonitor;  // src/core/stages/blowup.h
struct BodyContactScratch;  // src/core/stages/body_contact.h
struct SurfaceContactScratch;  // src/core/stages/contact.h

class World {
 public:
  // Builds the state from the model (initial positions, velocities, pins) and picks the time
  // step. The model must come from build_model() (it is trusted). Throws IsaError (isa.h) if
  // MASS_SPRING_SIM_ISA asks for a level that cannot be had: the one setting read from the
  // environment, checked before anything is simulated.
  explicit World(Model model);
  World(World&&) noexcept;
  World& operator=(World&&) noexcept;
  ~World();

  const Model& model() const { return model_; }
  const State& state() const { return d_.state; }

  // --- integrator (integrator.h) -------------------------------------------------------------
  IntegratorType integrator() const { return integrator_->type(); }
  // Switches the method between steps; the critical step and an automatic dt follow it.
  void set_integrator(IntegratorType type);
  Status set_integrator(const std::string& name);
  // What set_integrator(name) checks, alone; `type` (may be null) gets the method.
  static Status check_integrator(const std::string& name, IntegratorType* type = nullptr);
  Status set_projective_iterations(int iterations);
  // Threads of the central-difference step (1..64); the result is bit-identical on any count.
  Status set_threads(int threads);
  int threads() const { return threads_; }
  // The central-difference fast paths (scene key fast_path): allowed or not, and whether the
  // current scene and method take one (integrator central_difference, and every spring an edge
  // or shear spring of a cloth, grid_kernel.h, or every spring on the lattice of a cube,
  // lattice_kernel.h). Results of the fast and the general path differ by float rounding.
  void set_fast_path(bool enabled);
  bool fast_path_active() const {
    return integrator_->type() == IntegratorType::kCentralDifference && scratch_.fast_path;
  }
  // "grid fast path", "lattice fast path" or "general": the path the next step takes.
  const char* step_path() const {
    if (!fast_path_active()) return "general";
    return scratch_.lattice_path ? "lattice fast path" : "grid fast path";
  }
  // Threads the last step ran on: threads(), or 1 while one thread is measured faster
  // (thread_choice.h); always 1 for the other integrators, which run on the calling thread.
  int threads_in_use() const {
    return integrator_->type() == IntegratorType::kCentralDifference ? scratch_.threads_used : 1;
  }

  // --- time step ----------------------------------------------------------------------------
  double time_step_s() const { return d_.time_step_s; }
  const StabilityEstimate& stability() const { return d_.stability; }
  double critical_time_step_s() const { return d_.stability.critical_time_step_s; }
  // Fixed step [s] (> 0, finite). A step above the critical one is accepted (stability studies
  // need it); `warning` is set then.
  Status set_time_step(double dt_s, std::string* warning = nullptr);
  // Back to safety_factor * dt_cr, re-estimated whenever pins, cuts or parameters change.
  void set_time_step_auto();
  bool time_step_auto() const { return d_.time_step_auto; }
  // The integrator's own critical step: stable_omega_dt(xi) / omega_max (+inf for the
  // unconditionally stable methods); the stability() estimate holds omega_max and xi.
  // Number of substeps of at most the automatic step that fit `outer_step_s` (>= 1; saturates
  // at INT_MAX).
  int substeps_for(double outer_step_s) const;

  // --- stepping -----------------------------------------------------------------------------
  // One step. Returns false when the step was unstable: the state is rolled back to the last
  // good one, the event is counted and reported (instability()), and nothing NaN is kept.
  bool step();
  // `n` steps; stops early on instability. Returns the number of good steps taken. The same
  // bits, events and reports as `n` calls of step(). Without contact and tearing in the scene,
  // the steps up to each blow-up check run as one batch (Integrator::step_n): the grid fast
  // path's team then runs them without a barrier between the steps.
  int step_n(int n);
  // Steps from now up to and including the next blow-up check (1..32): a step_n() of at most
  // this many runs as one batch. For a caller that steps in pieces (the node, which looks for a
  // shutdown request between them).
  int steps_to_check() const;
  // After step() returned false (state rolled back): recovers with smaller steps. The critical
  // step is re-estimated at the rolled-back state (a large stretch raises omega_max), the step
  // becomes automatic and is halved (down to 1/64 of the automatic step) until reset().
  // Returns what was done, for diagnostics and events.
  std::string recover();
  double recovery_scale() const { return d_.recovery_scale; }

  // The blow-up check of step(), run now (step() runs it every 32 steps): a short run ends with
  // it. Returns false, rolled back and counted like step(), when the state is unstable.
  bool check_stability();
  // The energies that the check sums, each chunk on the thread of the last step whose cache
  // holds it (Integrator::run_on_team); `total`: the elastic energy too.
  using EnergySums = mass_spring_sim::EnergySums;
  EnergySums check_energy_sums(bool total);
  const InstabilityReport& instability() const { return instability_; }
  int instability_events() const { return d_.monitor.instability_events; }

  // --- operations (validated; nothing changes on error) -------------------------------------
  // Global index of local node `node` of `body`, or an error naming them. Lists of nodes may
  // not be longer than the body (no use for that beyond making a request expensive).
  Status resolve(const std::string& body, int node, int* global) const;
  // Pins (pinned = true) or unpins nodes. With `positions` (one per node, or empty), the
  // pinned nodes are moved there: a prescribed displacement at the next step.
  Status pin(const std::string& body, const std::vector<int>& nodes, bool pinned,
             const std::vector<Eigen::Vector3d>& positions = {});
  // The node follows `target` (prescribed displacement) until released.
  Status grab(const std::string& body, int node, const Eigen::Vector3d& target);
  // Several nodes at once (a tf-driven grasp), one target each; all validated first.
  Status grab(const std::string& body, const std::vector<int>& nodes,
              const std::vector<Eigen::Vector3d>& targets);
  Status release(const std::string& body, int node);
  Status release(const std::string& body, const std::vector<int>& nodes);
  // Removes the nodes and every spring and triangle that touches them. Other indices keep
  // their meaning. `springs_removed` may be null.
  Status cut(const std::string& body, const std::vector<int>& nodes, int* springs_removed);
  // Back to the scene's initial state (time 0, initial pins, nothing cut, nothing grabbed).
  void reset();
  // Multiplies the scene's stiffness and damping of one body's springs (live tuning).
  Status set_spring_scale(const std::string& body, double stiffness_scale, double damping_scale);
  Status set_environment_damping(double c_per_s);
  Status set_safety_factor(double factor);
  // What set_spring_scale checks (the body, then check_spring_scales), alone: a caller that
  // applies several changes at once checks them all first (with checks.h for the other two), so
  // that nothing changes when one is wrong.
  Status check_spring_scale(const std::string& body, double stiffness_scale,
                            double damping_scale) const;
  // The values in force (scene values until set; reset() keeps them).
  double stiffness_scale(int body) const {
    return d_.stiffness_scale[static_cast<std::size_t>(body)];
  }
  double damping_scale(int body) const { return d_.damping_scale[static_cast<std::size_t>(body)]; }
  double environment_damping_per_s() const { return d_.environment_damping_per_s; }
  double safety_factor() const { return d_.safety_factor; }

  // --- tearing, tool contact, reactions -----------------------------------------------------
  // Springs (model indices) that broke since the last call, in the order they broke; the step
  // removes a spring stretched beyond its tear length (scene key tear_strain).
  std::vector<int> take_torn_springs();
  // Moves obstacle `name` rigidly: its shape at `pose` (rotation, then translation) applied to
  // the scene's shape. Contact is enforced every step, so a fast tool does not tunnel.
  Status set_obstacle_pose(const std::string& name, const Pose3d& pose);
  // Obstacle k's pose (unaligned.h: stored unaligned, so that the World's layout does not depend
  // on the flags of the code that uses it).
  const Pose3d& obstacle_pose(int k) const { return d_.obstacle_poses[k]; }
  // The load the body puts on a group of its nodes (pinned or grabbed): the force
  // sum (f_springs + m g) over the group [N] and its moment about the group's centroid [N m].
  // A cloth hanging at rest loads its pins with exactly its weight.
  Status group_load(const std::string& body, const std::vector<int>& nodes, Eigen::Vector3d* force,
                    Eigen::Vector3d* moment, Eigen::Vector3d* centroid) const;
  // What body `body` put on obstacle `obstacle` by contact in the last step (stages/contact.h):
  // the force [N] and its moment [N m] about the origin of the obstacle's pose, both in the
  // world frame, and the nodes in contact. Zero before the first step and without contact.
  ContactLoad contact_load(int body, int obstacle) const;
  // What body `from` put on body `to` by body contact in the last step (scene key contact, with
  // bodies; stages/body_contact.h): the force [N] on `to`, its moment [N m] about the world's
  // origin, and in `nodes` the node-triangle pairs between the two. Zero before the first step,
  // without that contact, and for a body and itself.
  ContactLoad body_load(int from, int to) const;
  // The nodes a contact stage moved in the last step, ascending, each once: those an obstacle
  // pushed out and, with body contact, the node and the triangle's corners of every pair.
  // Empty before the first step and without contact (rviz's `contacts` markers show them).
  const std::vector<int>& contact_nodes() const { return contact_nodes_; }
  // FNV-1a hash of the state's bits (positions now and one step back, velocities, targets,
  // flags, time, step, obstacle poses): equal hashes mean bit-identical sessions (record and
  // replay).
  std::uint64_t state_hash() const;

  // --- save and load (world_state.h writes it to a file) ------------------------------------
  WorldState world_state() const;
  // Restores a WorldState of this model. Validated first, and nothing changes on error: sizes
  // (3 x N, N, S, one per body and per obstacle), finiteness, flags 0 or 1, a cut node neither
  // pinned nor grabbed, no live spring on a cut node, settings in their ranges. The message
  // names the field, e.g. "x: 3 x 12 given, the scene has 3 x 400". Afterwards the world steps
  // on exactly like the one the state was taken from.
  Status set_state(const WorldState& saved);

  // --- read-only views ----------------------------------------------------------------------
  Diagnostics diagnostics() const;
  // Springs that are alive, with the current scales: what the step integrates. Shape S_live.
  // Only i, j, stiffness, damping and rest_length are filled (family and tear_length are empty:
  // read them from model().springs at active_spring_index()).
  const Springs& active_springs() const { return active_; }
  // Model index of each active spring, shape S_live.
  const std::vector<int>& active_spring_index() const { return active_index_; }
  // Indices into model().triangles that are still alive (no vertex cut).
  const std::vector<int>& live_triangles() const { return live_triangles_; }
  // Position of the centre of mass of the live nodes of body b [m].
  Eigen::Vector3d body_center_of_mass(int b) const;
  // Nearest live node to `point` over all bodies; returns false if there is none.
  bool nearest_node(const Eigen::Vector3d& point, int* body, int* node, double* distance) const;

 private:
  void rebuild_active_springs();
  void rebuild_fixed_nodes();
  // Re-estimate dt_cr after any change; with an automatic step this also changes dt.
  void on_change();
  void restart_scheme();
  void take_snapshot();
  void roll_back();
  // What step() does after the integrator's step: the stages (src/core/stages/) the scene
  // declares (contact, tearing), then the blow-up checks.
  bool finish_step(bool finite);
  void check_tearing();
  // The blow-up monitor's check (stages/blowup.h); `total`: also the total-energy bound (a pass
  // over the springs), asked for on every kTotalEnergyEvery-th check only.
  std::string check_energy(bool total = true);
  void reset_energy_reference();
  // Counts and describes a detected blow-up, then rolls back.
  void report_instability(const std::string& reason);
  StepParams step_params() const;
  Status check_nodes(const std::string& body, const std::vector<int>& nodes, int* b) const;
  double auto_time_step_s() const;

  Model model_;
  WorldState d_;  // the mutable data (world_state.h); `carried` is held by integrator_
  std::unique_ptr<Integrator> integrator_;
  int threads_ = 1;
  bool fast_path_enabled_ = true;
  // Derived from d_, rebuilt by the operations:
  State snapshot_;                   // last state known good (instability roll-back)
  Springs active_;                   // live springs with the current scales
  std::vector<int> active_index_;    // model index of each active spring
  bool spring_damping_ = false;      // some active spring has damping
  std::vector<int> live_triangles_;
  StepScratch scratch_;
  std::vector<int> torn_;            // springs torn since take_torn_springs()
  std::vector<ContactLoad> contact_loads_;  // the last step's, [body * obstacles + obstacle]
  std::vector<ContactLoad> body_loads_;     // the last step's, [from * bodies + to]
  std::vector<int> contact_nodes_;          // the last step's (contact_nodes())
  std::unique_ptr<SurfaceContactScratch> surface_contact_;  // with an obstacle's surface only
  InstabilityReport instability_;
  std::unique_ptr<BlowUpMonitor> monitor_;  // its chunk slots; its memory is d_.monitor
  std::unique_ptr<BodyContactScratch> body_contact_;  // with a scene contact only
};

}  // namespace mass_spring_sim
