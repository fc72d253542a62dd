// The ranges of the values that come from outside: one check per value, used by every way in
// (a scene file through Settings::validate, a live setter of World, a state file through
// World::set_state), so that the three cannot drift apart. Each returns ok, or an error that
// names the field and the value: "safety_factor: must be in (0, 1], got 2". None changes anything.
#pragma once

#include <Eigen/Core>
#include <string>
#include <utility>
#include <vector>

namespace mass_spring_sim {

struct Model;       // model.h
struct WorldState;  // world_state.h

// Result of an operation on user input: ok, or a message that names what was wrong.
// Bad input never throws out of the World API and never changes anything: every operation
// validates first (world.h).
struct Status {
  bool ok = true;
  std::string message;

  static Status success(std::string msg = {}) { return Status{true, std::move(msg)}; }
  static Status error(std::string msg) { return Status{false, std::move(msg)}; }
  explicit operator bool() const { return ok; }
};

// Largest |coordinate| [m] of a position a command may give (pin positions, grab targets,
// obstacle poses, query points). Far beyond any scene that keeps the precision it needs (README:
// 1e-10 m at 1e6 m), yet squared distances (<= 1e19 m^2) and elastic energies k l^2 / 2 stay many
// orders of magnitude below overflow, so no command can push a finite request into Inf.
constexpr double kMaxCoordinateM = 1e9;

// The least safety factor: the automatic step at most 1000 times below that of factor 1 (a
// factor of 1e-300, valid in (0, 1], once asked for 2^31 - 1 substeps per outer step and the
// node's loop froze).
constexpr double kMinSafetyFactor = 1e-3;

// Largest factor live tuning puts on a body's spring stiffness or damping. omega_max grows as
// sqrt(k) and the damped limit (Eq. 9 with the correction) shrinks as 1/xi for large xi, so a
// factor of 1e6 already divides the critical step by 1e3 (stiffness) or more (damping): beyond
// it the substeps of one outer step explode and the loop stops answering.
constexpr double kMaxSpringScale = 1e6;

// Every component finite and |p_i| <= kMaxCoordinateM: "target: must be finite and within
// 1e+09 m, got (nan, 0, 0)".
Status check_position(const Eigen::Vector3d& p, const std::string& field);
// `points` [m] for `nodes` nodes: one a node ("NAME: 2 given for 3 nodes"), each as
// check_position, named NAME[k], or `one` for a single node when `one` is given.
Status check_points(const std::vector<Eigen::Vector3d>& points, std::size_t nodes,
                    const std::string& name, const char* one = nullptr);

// time_step [s]: > 0 and finite.
Status check_time_step(double dt_s);
// Coulomb friction coefficients: finite, in [0, kMaxFriction], kinetic <= static.
constexpr double kMaxFriction = 10.0;
Status check_friction(double mu_static, double mu_kinetic);
// safety_factor: in [kMinSafetyFactor, 1].
Status check_safety_factor(double factor);
// environment_damping [1/s]: >= 0 and finite.
Status check_environment_damping(double c_per_s);
// stiffness_scale in (0, kMaxSpringScale], damping_scale in [0, kMaxSpringScale].
Status check_spring_scales(double stiffness_scale, double damping_scale);
// projective_iterations, vbd_iterations: in 1..1000.
Status check_projective_iterations(int iterations);
Status check_vbd_iterations(int iterations);
// threads: in 1..64.
Status check_threads(int threads);
// recovery_scale (World::recover halves it from 1): in [1/64, 1].
Status check_recovery_scale(double scale);

// A WorldState of `model`, as World::set_state takes it: sizes (3 x N, N, S, one per body and
// per obstacle), finiteness, flags 0 or 1, a cut node neither pinned nor grabbed, no live spring
// on a cut node, every setting in the range of its check above, the carried fields of its
// integrator. The message names the field: "x: 3 x 12 given, the scene has 3 x 400".
Status check_world_state(const Model& model, const WorldState& w);

}  // namespace mass_spring_sim
