#include "obstacle_markers.h"

#include <Eigen/Geometry>

#include "conversions.h"

namespace mass_spring_sim {
namespace ros_layer {

namespace {

using visualization_msgs::Marker;

Marker shape(const std::string& frame_id, const ros::Time& stamp, int id, int type,
             const Eigen::Vector3d& position, const Eigen::Quaterniond& orientation,
             const Eigen::Vector3d& scale) {
  Marker m;
  m.header.frame_id = frame_id;
  m.header.stamp = stamp;
  m.ns = "obstacles";
  m.id = id;
  m.type = type;
  m.action = Marker::ADD;
  m.pose.position = to_point(position);
  m.pose.orientation.w = orientation.w();
  m.pose.orientation.x = orientation.x();
  m.pose.orientation.y = orientation.y();
  m.pose.orientation.z = orientation.z();
  m.scale = to_vector3(scale);
  m.color = rgba(0.6f, 0.6f, 0.65f, 0.6f);
  return m;
}

// Rotation taking the marker's z axis (cube thickness, cylinder axis) onto `axis`.
Eigen::Quaterniond z_onto(const Eigen::Vector3d& axis) {
  if (axis.norm() <= 0.0) return Eigen::Quaterniond::Identity();
  return Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), axis.normalized());
}

}  // namespace

void append_obstacle_markers(const World& world, const std::string& frame_id,
                             const ros::Time& stamp, visualization_msgs::MarkerArray& out) {
  const std::vector<Obstacle>& obstacles = world.model().obstacles;
  for (std::size_t k = 0; k < obstacles.size(); ++k) {
    const Obstacle& o = obstacles[k];
    const Eigen::Isometry3d pose = world.obstacle_pose(static_cast<int>(k));
    if (!pose.matrix().allFinite()) continue;  // never publish NaN
    const int id = 3 * static_cast<int>(k);
    const double d = 2.0 * o.radius_m;
    switch (o.type) {
      case ObstacleType::kPlane:
        out.markers.push_back(shape(
            frame_id, stamp, id, Marker::CUBE, pose * o.point, z_onto(pose.linear() * o.normal),
            {kPlaneMarkerSizeM, kPlaneMarkerSizeM, kPlaneMarkerThicknessM}));
        break;
      case ObstacleType::kSphere:
        out.markers.push_back(shape(frame_id, stamp, id, Marker::SPHERE, pose * o.point,
                                    Eigen::Quaterniond::Identity(), {d, d, d}));
        break;
      case ObstacleType::kCapsule: {
        const Eigen::Vector3d a = pose * o.point, b = pose * o.end;
        out.markers.push_back(shape(frame_id, stamp, id, Marker::CYLINDER, 0.5 * (a + b),
                                    z_onto(b - a), {d, d, (b - a).norm()}));
        out.markers.push_back(shape(frame_id, stamp, id + 1, Marker::SPHERE, a,
                                    Eigen::Quaterniond::Identity(), {d, d, d}));
        out.markers.push_back(shape(frame_id, stamp, id + 2, Marker::SPHERE, b,
                                    Eigen::Quaterniond::Identity(), {d, d, d}));
        break;
      }
    }
  }
}

}  // namespace ros_layer
}  // namespace mass_spring_sim
