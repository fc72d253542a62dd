#include "mass_spring_sim/core/settings.h"

#include "mass_spring_sim/core/checks.h"

#include <cmath>
#include <sstream>

namespace mass_spring_sim {

namespace {

struct IntegratorName {
  IntegratorType type;
  const char* name;
};

constexpr IntegratorName kIntegratorNames[] = {
    {IntegratorType::kCentralDifference, "central_difference"},
    {IntegratorType::kSymplecticEuler, "symplectic_euler"},
    {IntegratorType::kVelocityVerlet, "velocity_verlet"},
    {IntegratorType::kRk4, "rk4"},
    {IntegratorType::kImplicitEuler, "implicit_euler"},
    {IntegratorType::kProjectiveDynamics, "projective_dynamics"},
    {IntegratorType::kVertexBlockDescent, "vbd"},
    {IntegratorType::kBdf2, "bdf2"},
};

constexpr const char* kBoundNames[] = {"current_configuration", "any_configuration"};

}  // namespace

bool parse_time_step_bound(const std::string& name, TimeStepBound* out) {
  for (int b = 0; b < 2; ++b) {
    if (name == kBoundNames[b]) {
      *out = static_cast<TimeStepBound>(b);
      return true;
    }
  }
  return false;
}

bool parse_integrator(const std::string& name, IntegratorType* out) {
  for (const IntegratorName& n : kIntegratorNames) {
    if (name == n.name) {
      *out = n.type;
      return true;
    }
  }
  return false;
}

std::string integrator_name(IntegratorType type) {
  for (const IntegratorName& n : kIntegratorNames) {
    if (type == n.type) return n.name;
  }
  return "unknown";
}

std::string integrator_names() {
  std::string out;
  for (const IntegratorName& n : kIntegratorNames) {
    out += std::string(out.empty() ? "" : ", ") + n.name;
  }
  return out;
}

Status Settings::validate() const {
  if (!gravity_m_per_s2.allFinite()) {
    std::ostringstream msg;
    msg << "gravity: must be finite, got [" << gravity_m_per_s2.transpose() << "]";
    return Status::error(msg.str());
  }
  if (Status st = check_environment_damping(environment_damping_per_s); !st) return st;
  if (!time_step_auto) {
    if (Status st = check_time_step(time_step_s); !st) return st;
  }
  if (Status st = check_safety_factor(safety_factor); !st) return st;
  if (!std::isfinite(max_time_step_s) || max_time_step_s <= 0.0) {
    std::ostringstream msg;
    msg << "max_time_step: must be > 0 s, got " << max_time_step_s;
    return Status::error(msg.str());
  }
  if (Status st = check_projective_iterations(projective_iterations); !st) return st;
  if (Status st = check_vbd_iterations(vbd_iterations); !st) return st;
  if (Status st = check_threads(threads); !st) return st;
  if (frame_id.empty()) return Status::error("frame_id: must not be empty");
  return Status::success();
}

}  // namespace mass_spring_sim
