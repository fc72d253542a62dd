#include "drag_geometry.h"

#include <Eigen/Geometry>

#include <cmath>
#include <limits>

namespace mass_spring_sim {
namespace ros_layer {

bool parse_drag_mode(const std::string& name, DragMode* mode) {
  if (name == "offset") {
    *mode = DragMode::kOffset;
    return true;
  }
  if (name == "paper") {
    *mode = DragMode::kPaper;
    return true;
  }
  return false;
}

double distance_to_ray(const Eigen::Vector3d& eye, const Eigen::Vector3d& through,
                       const Eigen::Vector3d& p) {
  const Eigen::Vector3d r = p - eye;
  const double length = (through - eye).norm();
  if (!(length > 0.0)) return (p - through).norm();
  const Eigen::Vector3d u = (through - eye) / length;
  const double along = r.dot(u);
  if (along <= 0.0) return r.norm();  // behind the eye
  return (r - along * u).norm();
}

int nearest_to_ray(const std::vector<Eigen::Vector3d>& points, const Eigen::Vector3d& eye,
                   const Eigen::Vector3d& through) {
  constexpr double kTie = 1e-12;  // m
  int best = -1;
  double best_d = std::numeric_limits<double>::infinity();
  double best_depth = std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < points.size(); ++k) {
    const double d = distance_to_ray(eye, through, points[k]);
    if (!std::isfinite(d)) continue;
    const double depth = (points[k] - eye).norm();
    const bool nearer = d < best_d - kTie;
    const bool tie_in_front = std::abs(d - best_d) <= kTie && depth < best_depth;
    if (best < 0 || nearer || tie_in_front) {
      best = static_cast<int>(k);
      best_d = d;
      best_depth = depth;
    }
  }
  return best;
}

}  // namespace ros_layer
}  // namespace mass_spring_sim
