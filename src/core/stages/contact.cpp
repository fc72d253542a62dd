// Obstacle contact (contact.h).
#include "contact.h"

#include <algorithm>

namespace mass_spring_sim {

void apply_obstacle_contact(const Model& model, const std::vector<Pose3d>& poses,
                            const std::vector<std::uint8_t>& fixed, State* state) {
  // Each free node found inside an obstacle is put back on its surface along the outward normal,
  // and its velocity into the obstacle is removed (inelastic, frictionless contact). Positions
  // are corrected every step, so the scheme's next step sees the node outside.
  for (std::size_t k = 0; k < model.obstacles.size(); ++k) {
    const Obstacle& o = model.obstacles[k];
    const Pose3d& pose = poses[k];
    const Eigen::Vector3d p0 = pose * o.point;
    const Eigen::Vector3d p1 = pose * o.end;
    const Eigen::Vector3d plane_n = pose.linear() * o.normal;
    for (int n = 0; n < model.node_count(); ++n) {
      if (fixed[n]) continue;
      const Eigen::Vector3d x = state->x.col(n);
      Eigen::Vector3d normal;
      double depth = 0.0;  // > 0 inside
      if (o.type == ObstacleType::kPlane) {
        depth = -(x - p0).dot(plane_n);
        normal = plane_n;
      } else {
        Eigen::Vector3d c = p0;
        if (o.type == ObstacleType::kCapsule) {
          const Eigen::Vector3d ab = p1 - p0;
          const double len2 = ab.squaredNorm();
          const double t = len2 > 0.0 ? std::clamp((x - p0).dot(ab) / len2, 0.0, 1.0) : 0.0;
          c = p0 + t * ab;
        }
        const Eigen::Vector3d r = x - c;
        const double d = r.norm();
        depth = o.radius_m - d;
        normal = d > 1e-12 ? Eigen::Vector3d(r / d) : Eigen::Vector3d::UnitZ();
      }
      if (depth <= 0.0) continue;
      // The correction moves u_t and u_{t-dt} together, so that it adds no velocity (a
      // projection that did would inject energy through the lagged damping); then the
      // velocity into the obstacle is removed.
      state->x.col(n) += depth * normal;
      state->x_prev.col(n) += depth * normal;
      const double un = (state->x.col(n) - state->x_prev.col(n)).dot(normal);
      if (un < 0.0) state->x_prev.col(n) += un * normal;
      const double vn = state->v.col(n).dot(normal);
      if (vn < 0.0) state->v.col(n) -= vn * normal;
    }
  }
}

}  // namespace mass_spring_sim
