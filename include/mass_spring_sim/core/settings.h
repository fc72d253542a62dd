// World-wide settings of a scene: one struct, units in the names, defaults in one place,
// one validate() over the ranges of checks.h. The scene loader reads YAML onto these defaults.
#pragma once

#include <Eigen/Core>
#include <string>

#include "mass_spring_sim/core/checks.h"

namespace mass_spring_sim {

// The integrator ladder (integrator.h). Names as in scene files and on the command line.
enum class IntegratorType {
  kCentralDifference,   // "central_difference": the paper's explicit scheme (Eqs. 4-11)
  kSymplecticEuler,     // "symplectic_euler"
  kVelocityVerlet,      // "velocity_verlet"
  kRk4,                 // "rk4"
  kImplicitEuler,       // "implicit_euler": linearised backward Euler (Baraff and Witkin 1998)
  kProjectiveDynamics,  // "projective_dynamics": Liu, Bargteil, O'Brien and Kavan (2013)
  kVertexBlockDescent,  // "vbd": backward Euler by vertex block descent (Chen et al. 2024)
  kBdf2,                // "bdf2": second-order backward differences, solved as vbd is
};

// Which configuration the automatic time step must be stable for (stability.h).
enum class TimeStepBound {
  // "current_configuration": the tight bound for the springs' directions now, re-estimated on
  // every operation and after a detected blow-up (fast; a body that folds far from its rest
  // shape can outgrow it, and then is detected and recovered).
  kCurrentConfiguration,
  // "any_configuration": the direction-free block Gershgorin bound, stable whatever directions
  // the springs take (folds, crumples), as long as no spring is compressed below half its rest
  // length; smaller steps (1.2x to 1.7x on the shipped scenes).
  kAnyConfiguration,
};
bool parse_time_step_bound(const std::string& name, TimeStepBound* out);

// Name -> type. Returns false for an unknown name.
bool parse_integrator(const std::string& name, IntegratorType* out);
std::string integrator_name(IntegratorType type);
// "central_difference, symplectic_euler, ..." for messages.
std::string integrator_names();

// Contact between bodies and of a body with itself (scene key contact), only when declared:
// every live node is kept at least thickness_m from every live triangle of the bodies it may
// touch (stages/body_contact.h).
struct BodyContact {
  bool self = false;          // a body's nodes against its own triangles
  bool bodies = false;        // a body's nodes against the other bodies' triangles
  double thickness_m = 0.0;   // > 0, at most half the smallest rest length (checked at build)
  double friction_static = 0.0;
  double friction_kinetic = 0.0;
  bool active() const { return self || bodies; }
};

struct Settings {
  std::string frame_id = "world";
  Eigen::Vector3d gravity_m_per_s2{0.0, 0.0, -9.81};
  // c in C = c*M (Eq. 3), 1/s. Zero means no environmental damping pass at all.
  double environment_damping_per_s = 0.0;
  IntegratorType integrator = IntegratorType::kCentralDifference;
  // Time step in seconds; <= 0 with time_step_auto = true means safety_factor * dt_cr.
  bool time_step_auto = true;
  double time_step_s = 0.0;
  // In [kMinSafetyFactor, 1] (checks.h).
  double safety_factor = 0.9;
  TimeStepBound time_step_bound = TimeStepBound::kCurrentConfiguration;
  // Upper bound for an automatic step when the scene has no spring that limits it, and the
  // automatic step of the unconditionally stable integrators (s).
  double max_time_step_s = 1e-3;
  // Local/global iterations per step of projective_dynamics (1..1000).
  int projective_iterations = 10;
  // Gauss-Seidel sweeps per step of vbd (1..1000).
  int vbd_iterations = 10;
  // vbd corrects between its sweeps by a multigrid cycle (src/core/integrators/multigrid.h).
  bool vbd_multigrid = true;
  // Threads of the central-difference step (results are identical on any count).
  int threads = 1;
  // The central-difference fast path for cloths on a regular grid (grid_kernel.h): chosen at
  // scene build when every spring is an edge or shear spring of a cloth; spring forces in float,
  // positions in double. false: always the general double-precision path.
  bool fast_path = true;
  BodyContact contact;

  // Checks every value (the ranges of checks.h); the message names the key and the value.
  Status validate() const;
};

}  // namespace mass_spring_sim
