#include "mass_spring_sim/core/settings.h"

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

std::string time_step_bound_name(TimeStepBound bound) {
  return kBoundNames[static_cast<int>(bound)];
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

Status Settings::check_vbd_iterations(int iterations) {
  if (iterations < 1 || iterations > 1000) {
    return Status::error("vbd_iterations: must be in 1..1000, got " + std::to_string(iterations));
  }
  return Status::success();
}

Status Settings::check_safety_factor(double factor) {
  std::ostringstream msg;
  if (!std::isfinite(factor) || factor <= 0.0 || factor > 1.0) {
    msg << "safety_factor: must be in (0, 1], got " << factor;
    return Status::error(msg.str());
  }
  if (factor < kMinSafetyFactor) {
    msg << "safety_factor: must be at least " << kMinSafetyFactor
        << " (the substeps would grow more than 1000 times), got " << factor;
    return Status::error(msg.str());
  }
  return Status::success();
}

Status Settings::validate() const {
  std::ostringstream msg;
  if (!gravity_m_per_s2.allFinite()) {
    msg << "gravity: must be finite, got [" << gravity_m_per_s2.transpose() << "]";
    return Status::error(msg.str());
  }
  if (!std::isfinite(environment_damping_per_s) || environment_damping_per_s < 0.0) {
    msg << "environment_damping: must be >= 0 1/s, got " << environment_damping_per_s;
    return Status::error(msg.str());
  }
  if (!time_step_auto && (!std::isfinite(time_step_s) || time_step_s <= 0.0)) {
    msg << "time_step: must be > 0 s or 'auto', got " << time_step_s;
    return Status::error(msg.str());
  }
  if (Status st = check_safety_factor(safety_factor); !st) return st;
  if (!std::isfinite(max_time_step_s) || max_time_step_s <= 0.0) {
    msg << "max_time_step: must be > 0 s, got " << max_time_step_s;
    return Status::error(msg.str());
  }
  if (projective_iterations < 1 || projective_iterations > 1000) {
    msg << "projective_iterations: must be in 1..1000, got " << projective_iterations;
    return Status::error(msg.str());
  }
  if (Status st = check_vbd_iterations(vbd_iterations); !st) return st;
  if (threads < 1 || threads > 64) {
    msg << "threads: must be in 1..64, got " << threads;
    return Status::error(msg.str());
  }
  if (frame_id.empty()) return Status::error("frame_id: must not be empty");
  return Status::success();
}

}  // namespace mass_spring_sim
