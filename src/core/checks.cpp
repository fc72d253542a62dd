// The one range of each value from outside (checks.h).
#include "mass_spring_sim/core/checks.h"

#include <cmath>
#include <sstream>

namespace mass_spring_sim {

namespace {

template <typename T>
Status refused(const char* field, const std::string& rule, T value) {
  std::ostringstream m;
  m << field << ": must be " << rule << ", got " << value;
  return Status::error(m.str());
}

Status in_range(const char* field, int value, int lo, int hi) {
  if (value >= lo && value <= hi) return Status::success();
  return refused(field, "in " + std::to_string(lo) + ".." + std::to_string(hi), value);
}

}  // namespace

Status check_position(const Eigen::Vector3d& p, const std::string& field) {
  if (p.allFinite() && p.cwiseAbs().maxCoeff() <= kMaxCoordinateM) return Status::success();
  std::ostringstream m;
  m << field << ": must be finite and within " << kMaxCoordinateM << " m, got (" << p.x() << ", "
    << p.y() << ", " << p.z() << ")";
  return Status::error(m.str());
}

Status check_time_step(double dt_s) {
  if (std::isfinite(dt_s) && dt_s > 0.0) return Status::success();
  return refused("time_step", "> 0 s and finite", dt_s);
}

Status check_safety_factor(double factor) {
  if (!std::isfinite(factor) || factor <= 0.0 || factor > 1.0) {
    return refused("safety_factor", "in (0, 1]", factor);
  }
  if (factor < kMinSafetyFactor) {
    std::ostringstream rule;
    rule << "at least " << kMinSafetyFactor << " (the substeps would grow more than 1000 times)";
    return refused("safety_factor", rule.str(), factor);
  }
  return Status::success();
}

Status check_environment_damping(double c_per_s) {
  if (std::isfinite(c_per_s) && c_per_s >= 0.0) return Status::success();
  return refused("environment_damping", ">= 0 1/s", c_per_s);
}

Status check_spring_scales(double stiffness_scale, double damping_scale) {
  if (!std::isfinite(stiffness_scale) || stiffness_scale <= 0.0) {
    return refused("stiffness_scale", "> 0", stiffness_scale);
  }
  if (!std::isfinite(damping_scale) || damping_scale < 0.0) {
    return refused("damping_scale", ">= 0", damping_scale);
  }
  std::ostringstream rule;
  rule << "at most " << kMaxSpringScale << " (the critical step would shrink more than 1000 times)";
  if (stiffness_scale > kMaxSpringScale) {
    return refused("stiffness_scale", rule.str(), stiffness_scale);
  }
  if (damping_scale > kMaxSpringScale) return refused("damping_scale", rule.str(), damping_scale);
  return Status::success();
}

Status check_projective_iterations(int iterations) {
  return in_range("projective_iterations", iterations, 1, 1000);
}

Status check_vbd_iterations(int iterations) {
  return in_range("vbd_iterations", iterations, 1, 1000);
}

Status check_threads(int threads) { return in_range("threads", threads, 1, 64); }

Status check_recovery_scale(double scale) {
  if (std::isfinite(scale) && scale >= 1.0 / 64.0 && scale <= 1.0) return Status::success();
  return refused("recovery_scale", "in [1/64, 1]", scale);
}

}  // namespace mass_spring_sim
