// World-wide settings of a scene: one struct, units in the names, defaults in one place,
// one validate() (STYLE.md principle 5). The scene loader reads YAML onto these defaults.
#pragma once

#include <Eigen/Core>
#include <string>

#include "mass_spring_sim/core/status.h"

namespace mass_spring_sim {

enum class IntegratorType {
  kCentralDifference,  // the paper's explicit central-difference scheme (Eqs. 4-11)
};

// "central_difference" -> kCentralDifference. Returns false for an unknown name.
bool parse_integrator(const std::string& name, IntegratorType* out);
std::string integrator_name(IntegratorType type);

struct Settings {
  std::string frame_id = "world";
  Eigen::Vector3d gravity_m_per_s2{0.0, 0.0, -9.81};
  // c in C = c*M (Eq. 3), 1/s. Zero means no environmental damping pass at all.
  double environment_damping_per_s = 0.0;
  IntegratorType integrator = IntegratorType::kCentralDifference;
  // Time step in seconds; <= 0 with time_step_auto = true means safety_factor * dt_cr.
  bool time_step_auto = true;
  double time_step_s = 0.0;
  double safety_factor = 0.9;
  // Upper bound for an automatic step when the scene has no spring that limits it (s).
  double max_time_step_s = 1e-3;

  // Checks every value; the message names the key and the value. Changes nothing.
  Status validate() const;
};

}  // namespace mass_spring_sim
