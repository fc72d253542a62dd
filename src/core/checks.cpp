// The one range of each value from outside (checks.h).
#include "mass_spring_sim/core/checks.h"

#include <cmath>
#include <sstream>
#include <utility>

#include "mass_spring_sim/core/integrator.h"
#include "mass_spring_sim/core/model.h"
#include "mass_spring_sim/core/settings.h"
#include "mass_spring_sim/core/world_state.h"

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

Status check_points(const std::vector<Eigen::Vector3d>& points, std::size_t nodes,
                    const std::string& name, const char* one) {
  if (points.size() != nodes) {
    std::ostringstream m;
    m << name << ": " << points.size() << " given for " << nodes << " nodes";
    return Status::error(m.str());
  }
  for (std::size_t k = 0; k < points.size(); ++k) {
    const std::string field =
        one != nullptr && nodes == 1 ? std::string(one) : name + "[" + std::to_string(k) + "]";
    if (Status st = check_position(points[k], field); !st) return st;
  }
  return Status::success();
}

Status check_time_step(double dt_s) {
  if (std::isfinite(dt_s) && dt_s > 0.0) return Status::success();
  return refused("time_step", "> 0 s and finite", dt_s);
}

Status check_friction(double mu_static, double mu_kinetic) {
  const std::string range = "in [0, " + std::to_string(static_cast<int>(kMaxFriction)) + "]";
  if (!std::isfinite(mu_static) || mu_static < 0.0 || mu_static > kMaxFriction)
    return refused("friction.static", range, mu_static);
  if (!std::isfinite(mu_kinetic) || mu_kinetic < 0.0 || mu_kinetic > kMaxFriction)
    return refused("friction.kinetic", range, mu_kinetic);
  if (mu_kinetic > mu_static) {
    std::ostringstream rule;
    rule << "at most friction.static (" << mu_static << ")";
    return refused("friction.kinetic", rule.str(), mu_kinetic);
  }
  return Status::success();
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

namespace {

std::string shape(const Matrix3Xd& m) {
  return std::to_string(m.rows()) + " x " + std::to_string(m.cols());
}

// A 3 x n matrix of finite values, or an error naming `field` and the first bad entry.
Status check_field(const char* field, const Matrix3Xd& m, int n) {
  if (m.rows() != 3 || m.cols() != n) {
    return Status::error(std::string(field) + ": " + shape(m) + " given, the scene has 3 x " +
                         std::to_string(n));
  }
  for (Eigen::Index c = 0; c < m.cols(); ++c) {
    for (int r = 0; r < 3; ++r) {
      if (!std::isfinite(m(r, c))) {
        return Status::error(std::string(field) + "(" + std::to_string(r) + ", " +
                             std::to_string(c) + "): not finite");
      }
    }
  }
  return Status::success();
}

Status check_flags(const char* field, const std::vector<std::uint8_t>& f, std::size_t n,
                   const char* what) {
  if (f.size() != n) {
    return Status::error(std::string(field) + ": " + std::to_string(f.size()) +
                         " given, the scene has " + std::to_string(n) + " " + what);
  }
  for (std::size_t k = 0; k < f.size(); ++k) {
    if (f[k] > 1) {
      return Status::error(std::string(field) + "[" + std::to_string(k) +
                           "]: must be 0 or 1, got " + std::to_string(f[k]));
    }
  }
  return Status::success();
}

// The State's arrays: shapes, finite values, flags, no prescribed or connected cut node.
Status check_state(const Model& model, const State& s) {
  const int n = model.node_count();
  for (const auto& [field, m] : {std::pair<const char*, const Matrix3Xd*>{"x", &s.x},
                                 {"x_prev", &s.x_prev}, {"v", &s.v}, {"target", &s.target}}) {
    if (Status st = check_field(field, *m, n); !st) return st;
  }
  if (Status st = check_flags("pinned", s.pinned, n, "nodes"); !st) return st;
  if (Status st = check_flags("alive", s.alive, n, "nodes"); !st) return st;
  if (Status st = check_flags("grabbed", s.grabbed, n, "nodes"); !st) return st;
  if (Status st = check_flags("spring_alive", s.spring_alive, model.springs.size(), "springs");
      !st)
    return st;
  for (int k = 0; k < n; ++k) {
    if (!s.alive[k] && (s.pinned[k] || s.grabbed[k])) {
      return Status::error(std::string(s.pinned[k] ? "pinned" : "grabbed") + "[" +
                           std::to_string(k) + "]: node " + std::to_string(k) +
                           " is cut (alive = 0)");
    }
  }
  for (int k = 0; k < model.spring_count(); ++k) {
    const int i = model.springs.i[k], j = model.springs.j[k];
    if (s.spring_alive[k] && (!s.alive[i] || !s.alive[j])) {
      return Status::error("spring_alive[" + std::to_string(k) + "]: spring " +
                           std::to_string(k) + " joins node " + std::to_string(s.alive[i] ? j : i) +
                           ", which is cut");
    }
  }
  if (!(std::isfinite(s.time_s) && s.time_s >= 0.0)) {
    return refused("time", ">= 0 s and finite", s.time_s);
  }
  if (s.step < 0) return Status::error("step: must be >= 0, got " + std::to_string(s.step));
  return Status::success();
}

// The settings that operations change.
Status check_settings(const Model& model, const WorldState& w) {
  const std::size_t nb = model.bodies.size();
  if (Status st = check_time_step(w.time_step_s); !st) return st;
  if (Status st = check_recovery_scale(w.recovery_scale); !st) return st;
  if (w.stiffness_scale.size() != nb || w.damping_scale.size() != nb) {
    return Status::error("stiffness_scale, damping_scale: one per body expected (" +
                         std::to_string(nb) + "), got " + std::to_string(w.stiffness_scale.size()) +
                         " and " + std::to_string(w.damping_scale.size()));
  }
  for (std::size_t b = 0; b < nb; ++b) {
    if (Status st = check_spring_scales(w.stiffness_scale[b], w.damping_scale[b]); !st) {
      return Status::error(st.message + " (body '" + model.bodies[b].name + "')");
    }
  }
  if (Status st = check_environment_damping(w.environment_damping_per_s); !st) return st;
  if (Status st = check_safety_factor(w.safety_factor); !st) return st;
  if (Status st = check_projective_iterations(w.projective_iterations); !st) return st;
  return Status::success();
}

// The estimate, the obstacles' poses, the integrator's fields, the blow-up monitor's memory.
Status check_carried(const Model& model, const WorldState& w) {
  const int n = model.node_count();
  // The estimate may be +inf (no spring limits the step), never NaN or negative.
  if (!(w.stability.omega_max_rad_per_s >= 0.0) ||
      !std::isfinite(w.stability.omega_max_rad_per_s) || !(w.stability.damping_ratio >= 0.0) ||
      !(w.stability.critical_time_step_s > 0.0)) {
    return Status::error("stability: omega_max, damping_ratio must be >= 0 and finite, "
                         "critical_time_step > 0");
  }
  if (w.obstacle_poses.size() != model.obstacles.size()) {
    return Status::error("obstacle_poses: " + std::to_string(w.obstacle_poses.size()) +
                         " given, the scene has " + std::to_string(model.obstacles.size()) +
                         " obstacles");
  }
  for (std::size_t k = 0; k < w.obstacle_poses.size(); ++k) {
    const Eigen::Matrix3d r = w.obstacle_poses[k].linear();
    if (!w.obstacle_poses[k].matrix().allFinite() ||
        !(r.transpose() * r).isIdentity(1e-9) || !w.obstacle_poses[k].matrix().row(3).isApprox(
                                                      Eigen::RowVector4d(0, 0, 0, 1))) {
      return Status::error("obstacle_poses[" + std::to_string(k) +
                           "]: not a finite rigid transform");
    }
  }
  if (integrator_name(w.integrator) == "unknown") return Status::error("integrator: unknown");
  const std::size_t carried = make_integrator(w.integrator)->carried().size();
  if (w.carried.size() != carried) {
    return Status::error("carried: " + std::to_string(w.carried.size()) + " fields given, " +
                         integrator_name(w.integrator) + " carries " + std::to_string(carried));
  }
  for (const Matrix3Xd& f : w.carried) {
    if (Status st = check_field("carried", f, n); !st) return st;
  }
  for (double e : {w.monitor.last_check_energy_j, w.monitor.reference_energy_j,
                   w.monitor.reference_scale_j}) {
    if (!std::isfinite(e)) return Status::error("energy reference: not finite");
  }
  if (w.monitor.growth_checks < 0 || w.monitor.instability_events < 0)
    return Status::error("growth_checks, instability_events: must be >= 0");

  return Status::success();
}

}  // namespace

Status check_world_state(const Model& model, const WorldState& w) {
  if (Status st = check_state(model, w.state); !st) return st;
  if (Status st = check_settings(model, w); !st) return st;
  return check_carried(model, w);
}

}  // namespace mass_spring_sim
