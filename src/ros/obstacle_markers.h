// rviz markers of the scene's obstacles (tool contact), namespace "obstacles", at their current
// poses (World::obstacle_pose()): a plane as a thin CUBE, a sphere as a SPHERE, a capsule as a
// CYLINDER and two SPHEREs. Obstacle k uses ids 3k, 3k + 1, 3k + 2 (only 3k unless a capsule).
// Read-only: builds messages from a const World.
#pragma once

#include <visualization_msgs/MarkerArray.h>

#include <string>

#include "mass_spring_sim/core/world.h"

namespace mass_spring_sim {
namespace ros_layer {

// Side of the square drawn for a plane [m] (a plane is infinite; this is only what is shown).
constexpr double kPlaneMarkerSizeM = 2.0;
constexpr double kPlaneMarkerThicknessM = 0.002;

// Appends the obstacle markers to `out` (nothing when the scene has no obstacles).
void append_obstacle_markers(const World& world, const std::string& frame_id,
                             const ros::Time& stamp, visualization_msgs::MarkerArray& out);

}  // namespace ros_layer
}  // namespace mass_spring_sim
