// Interaction in rviz through interactive markers (server namespace ~interaction), as in the
// paper: with rviz's Interact tool a person clicks on a body and drags; the node nearest the
// click follows the mouse (a prescribed displacement, i.e. a grab) until the button is released.
// A right-click menu on the body offers Pin here, Unpin, Cut here and Release. Pinned nodes show
// a handle that can be dragged to move the pin.
//
// Interactive markers are kept few (rviz slows to 3 fps at 1000 of them): one per body and one
// per pinned node, up to ~max_pin_handles.
//
// Feedback never touches the World: it becomes Commands, collected here and taken by the node,
// which applies them between steps. The World is only read (nearest node, positions).
#pragma once

#include <interactive_markers/interactive_marker_server.h>
#include <interactive_markers/menu_handler.h>
#include <ros/node_handle.h>

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "drag_geometry.h"
#include "markers.h"
#include "mass_spring_sim/core/session.h"
#include "mass_spring_sim/core/world.h"

namespace mass_spring_sim {
namespace ros_layer {

class Interaction {
 public:
  // The server lives at <private namespace>/interaction. Its callbacks run on the global
  // callback queue (no spin thread), i.e. inside the node's ros::spinOnce().
  Interaction(ros::NodeHandle& private_nh, int max_pin_handles);

  // Where rviz's camera is, in the markers' frame; false when unknown (then a pick falls back
  // to the node nearest the point under the cursor).
  using EyeLookup = std::function<bool(Eigen::Vector3d* eye)>;
  // How a drag picks and moves its node (drag_geometry.h; default offset). With kPaper every
  // pick (drag, Pin here, Unpin, Cut here) takes the node nearest the ray from `eye` through the
  // pointer, and a drag moves the node to the pointer.
  void set_drag_mode(DragMode mode, EyeLookup eye);

  // A new world (scene load): everything is rebuilt. `world` and `markers` must outlive the
  // next set_world() call.
  void set_world(const World& world, const MarkerBuilder& markers, const std::string& frame_id);
  // Refreshes the body click targets and the pin handles.
  void update();
  // Commands produced by feedback since the last call, in arrival order.
  std::vector<Command> take_commands();
  // True between MOUSE_DOWN and MOUSE_UP on a body.
  bool dragging() const { return drag_.active; }
  // Feedback messages refused so far (check_feedback), for diagnostics.
  std::int64_t rejected_feedback() const { return rejected_feedback_; }
  // Why a feedback message is refused, or ok: the frame must be the markers' frame, the pose
  // finite, within kMaxCoordinateM and a unit quaternion, the mouse point (when marked valid)
  // finite and within range. Anyone may publish on ~interaction/feedback.
  Status check_feedback(const visualization_msgs::InteractiveMarkerFeedback& f) const;

 private:
  struct Drag {
    bool active = false;
    std::string marker;       // interactive marker being dragged
    int body = -1;
    int node = -1;            // local index
    bool pin = false;         // the node is pinned: the drag moves its pin (no grab, no release)
    Eigen::Vector3d node_start{0.0, 0.0, 0.0};    // the drag's anchor (drag_anchor)
    Eigen::Vector3d pose_start{0.0, 0.0, 0.0};    // marker position at MOUSE_DOWN
    Eigen::Vector3d pose_current{0.0, 0.0, 0.0};  // marker position now (rviz moves it)
  };

  void on_body_feedback(int body, const visualization_msgs::InteractiveMarkerFeedbackConstPtr& f);
  void on_pin_feedback(int body, int node,
                       const visualization_msgs::InteractiveMarkerFeedbackConstPtr& f);
  void on_menu(int body, const visualization_msgs::InteractiveMarkerFeedbackConstPtr& f);
  // check_feedback(); on refusal, counts it and puts the marker's pose back (restore_pose).
  bool accept(const visualization_msgs::InteractiveMarkerFeedback& f);
  // The server copies a POSE_UPDATE's pose into its pending update before it calls us: a
  // refused pose would go out on ~interaction/update with the next applyChanges(). This sets
  // the marker back to where the node has it.
  void restore_pose(const std::string& marker);
  void insert_body_marker(int body);
  void update_pin_handles();
  // Nearest live node of `body` to p (local index); pinned_only restricts to pinned nodes.
  int nearest_in_body(int body, const Eigen::Vector3d& p, bool pinned_only) const;
  // The node a click at the 3-D point p picks: nearest_in_body, or with kPaper the node nearest
  // the ray from the camera through p (nearest_to_ray).
  int pick(int body, const Eigen::Vector3d& p, bool pinned_only) const;
  void start_drag(int body, const visualization_msgs::InteractiveMarkerFeedback& f);
  static std::string pin_marker_name(const std::string& body, int node);

  std::unique_ptr<interactive_markers::InteractiveMarkerServer> server_;
  interactive_markers::MenuHandler menu_;
  interactive_markers::MenuHandler::EntryHandle pin_entry_ = 0, unpin_entry_ = 0,
                                                cut_entry_ = 0, release_entry_ = 0;
  int max_pin_handles_ = 16;
  DragMode drag_mode_ = DragMode::kOffset;
  EyeLookup eye_;
  const World* world_ = nullptr;            // observed, not owned
  const MarkerBuilder* markers_ = nullptr;  // observed, not owned
  std::string frame_id_;
  Drag drag_;
  std::string dragged_pin_;                        // pin handle being dragged, or empty
  std::map<std::string, Eigen::Vector3d> handles_;  // pin handle name -> last published position
  std::vector<Command> pending_;
  std::int64_t rejected_feedback_ = 0;
};

}  // namespace ros_layer
}  // namespace mass_spring_sim
