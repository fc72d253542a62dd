// Conversions between the core's Eigen types and ROS messages. No physics.
#pragma once

#include <Eigen/Core>
#include <geometry_msgs/Point.h>
#include <geometry_msgs/Pose.h>
#include <geometry_msgs/Vector3.h>
#include <std_msgs/ColorRGBA.h>

#include <cstdint>
#include <string>
#include <vector>

#include "mass_spring_sim/Event.h"
#include "mass_spring_sim/core/diagnostics.h"
#include "mass_spring_sim/core/session.h"
#include "mass_spring_sim/core/world.h"
#include "snapshot.h"

namespace mass_spring_sim {
namespace ros_layer {

inline geometry_msgs::Point to_point(const Eigen::Vector3d& v) {
  geometry_msgs::Point p;
  p.x = v.x();
  p.y = v.y();
  p.z = v.z();
  return p;
}

inline geometry_msgs::Vector3 to_vector3(const Eigen::Vector3d& v) {
  geometry_msgs::Vector3 p;
  p.x = v.x();
  p.y = v.y();
  p.z = v.z();
  return p;
}

inline Eigen::Vector3d to_eigen(const geometry_msgs::Point& p) { return {p.x, p.y, p.z}; }

inline std_msgs::ColorRGBA rgba(float r, float g, float b, float a = 1.0f) {
  std_msgs::ColorRGBA c;
  c.r = r;
  c.g = g;
  c.b = b;
  c.a = a;
  return c;
}

// A pose from a message: position as check_position() (finite, within kMaxCoordinateM), the
// orientation finite and a unit quaternion to 1e-3 (what rviz sends). Errors name `field`.
Status check_pose(const geometry_msgs::Pose& pose, const std::string& field);

// A Session's event as a ~events message and back (header.seq is the event's seq; stamp and
// frame_id are the publisher's).
Event to_message(const SessionEvent& e);
SessionEvent from_message(const Event& msg);

// Node index of each global node -> its body index. Shape N.
std::vector<int> node_to_body(const Model& model);

// Fills `out`. Returns false if anything is non-finite (critical_time_step_s may be +inf):
// a NaN is never published.
bool fill_snapshot(const World& world, const LoopInfo& loop, const std::string& frame_id,
                   StateSnapshot& out);

}  // namespace ros_layer
}  // namespace mass_spring_sim
