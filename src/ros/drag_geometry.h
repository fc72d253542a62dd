// The geometry of a drag in rviz, without ROS (tested in test/ros/test_ros_layer.cpp).
//
// Two ways to drag (~drag_mode, README "Parameters"):
//   offset (the default): the node nearest the 3-D point under the cursor (the hit point rviz
//     reports with MOUSE_DOWN) is grabbed where it is and follows the pointer's displacement;
//   paper: as the paper does it, the node nearest the mouse pointer on the screen, i.e. nearest
//     the ray from the camera through the pointer, is grabbed and moved to the pointer itself.
// In both, while the button is held the pointer's 3-D point moves as rviz moves the marker
// (the marker keeps the point grabbed under the cursor), so a target is
// anchor + (marker position now - marker position at MOUSE_DOWN), with the anchor the node's
// position (offset) or the pointer's point at MOUSE_DOWN (paper).
#pragma once

#include <Eigen/Core>

#include <string>
#include <vector>

namespace mass_spring_sim {
namespace ros_layer {

enum class DragMode { kOffset, kPaper };

// "offset" / "paper" -> the mode; false for any other name.
bool parse_drag_mode(const std::string& name, DragMode* mode);

// Distance [m] of p from the ray that starts at `eye` and passes through `through`. A point
// behind the eye is measured from the eye; eye == through gives the distance to that point.
double distance_to_ray(const Eigen::Vector3d& eye, const Eigen::Vector3d& through,
                       const Eigen::Vector3d& p);

// Index in `points` of the point nearest that ray; among points equally near (within 1e-12 m),
// the one nearer the eye (in front on the screen), then the first. -1 when `points` is empty.
int nearest_to_ray(const std::vector<Eigen::Vector3d>& points, const Eigen::Vector3d& eye,
                   const Eigen::Vector3d& through);

// Where a grabbed node goes: anchor + (pose_now - pose_start) (see the top of this file).
inline Eigen::Vector3d drag_target(const Eigen::Vector3d& anchor,
                                   const Eigen::Vector3d& pose_start,
                                   const Eigen::Vector3d& pose_now) {
  return anchor + (pose_now - pose_start);
}

// The anchor of a drag: the node's position (offset) or the pointer's point (paper).
inline Eigen::Vector3d drag_anchor(DragMode mode, const Eigen::Vector3d& node,
                                   const Eigen::Vector3d& pointer) {
  return mode == DragMode::kPaper ? pointer : node;
}

}  // namespace ros_layer
}  // namespace mass_spring_sim
