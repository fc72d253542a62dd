// mass_spring_node: the thin ROS class around a World. Parameters in, commands in, messages out;
// no physics here.
//
// Threading assumption: everything runs on ONE thread. run() is a loop of
//   ros::spinOnce()  ->  apply queued commands  ->  one outer step  ->  publish  ->  pace
// Service and interactive-marker callbacks are only ever called from that ros::spinOnce() (the
// node uses the global callback queue, no AsyncSpinner, and the interactive-marker server has no
// spin thread), so every callback falls between two steps and the World needs no lock. This is
// only safe because the node is single-threaded: adding a spinner thread would break it.
#pragma once

#include <diagnostic_updater/diagnostic_updater.h>
#include <ros/ros.h>
#include <std_srvs/SetBool.h>
#include <std_srvs/Trigger.h>
#include <tf2_ros/transform_broadcaster.h>
#include <visualization_msgs/MarkerArray.h>

#include <memory>
#include <string>
#include <vector>

#include "mass_spring_sim/Cut.h"
#include "mass_spring_sim/Grab.h"
#include "mass_spring_sim/LoadScene.h"
#include "mass_spring_sim/NearestNode.h"
#include "mass_spring_sim/Pin.h"
#include "mass_spring_sim/Release.h"
#include "mass_spring_sim/Step.h"
#include "mass_spring_sim/core/world.h"
#include "mass_spring_sim/ros/commands.h"
#include "mass_spring_sim/ros/interaction.h"
#include "mass_spring_sim/ros/markers.h"
#include "mass_spring_sim/ros/params.h"
#include "mass_spring_sim/ros/snapshot.h"
#include "mass_spring_sim/ros/state_message.h"

namespace mass_spring_sim {
namespace ros_layer {

class SimulationNode {
 public:
  SimulationNode(const ros::NodeHandle& nh, const ros::NodeHandle& private_nh);

  // Reads and validates the parameters, loads the scene, advertises everything.
  // On error nothing is advertised and the status says what was wrong.
  Status init();
  // The single-threaded loop; returns when ROS shuts down.
  void run();

 private:
  // Loads and builds a scene; `world` is only set on success.
  Status load_world(const std::string& path, std::unique_ptr<World>* world) const;
  void swap_in(std::unique_ptr<World> world, const std::string& path);

  // One outer step of ~outer_step simulated seconds, split in substeps. Returns false if the
  // world reported an instability (it rolled back itself).
  bool outer_step();
  int substeps() const;
  CommandResult execute(const Command& command);
  void publish_event(Event event);
  void publish_outputs(const ros::WallTime& now);
  void publish_state(const ros::Time& stamp);
  void publish_markers(const ros::Time& stamp);
  void publish_tf(const ros::Time& stamp);
  void publish_clock();
  ros::Time stamp_now() const;
  void pace();
  void measure(const ros::WallTime& now);
  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& status);

  // Services (member functions: advertiseService with lambdas is ambiguous in roscpp).
  bool on_pin(Pin::Request& req, Pin::Response& res);
  bool on_grab(Grab::Request& req, Grab::Response& res);
  bool on_release(Release::Request& req, Release::Response& res);
  bool on_cut(Cut::Request& req, Cut::Response& res);
  bool on_nearest_node(NearestNode::Request& req, NearestNode::Response& res);
  bool on_step(Step::Request& req, Step::Response& res);
  bool on_load_scene(LoadScene::Request& req, LoadScene::Response& res);
  bool on_reset(std_srvs::Trigger::Request& req, std_srvs::Trigger::Response& res);
  bool on_pause(std_srvs::SetBool::Request& req, std_srvs::SetBool::Response& res);

  ros::NodeHandle nh_;
  ros::NodeHandle pnh_;
  NodeParams params_;
  std::string frame_id_;
  std::string scene_path_;

  std::unique_ptr<World> world_;
  std::unique_ptr<MarkerBuilder> markers_;
  std::unique_ptr<Interaction> interaction_;
  bool scene_fixed_dt_ = false;  // the scene fixed dt: keep it, substeps = outer / dt
  bool scene_changed_ = true;    // next marker array starts with DELETEALL
  bool paused_ = false;

  StatePublisher state_pub_;
  StateSnapshot snapshot_;
  ros::Publisher markers_pub_;
  ros::Publisher events_pub_;
  ros::Publisher clock_pub_;
  std::vector<ros::ServiceServer> services_;
  tf2_ros::TransformBroadcaster tf_;
  std::unique_ptr<diagnostic_updater::Updater> diagnostics_;
  std::uint32_t event_seq_ = 0;

  // Simulated clock [s] of this node: clock_start + every simulated second so far. Monotone
  // (reset and load_scene do not turn it back), it drives /clock and the stamps.
  double clock_s_ = 0.0;
  ros::Time last_tf_stamp_;
  visualization_msgs::MarkerArray marker_array_;

  // Pacing (wall clock): sim seconds since the anchor should take (sim / real_time_factor).
  ros::WallTime wall_anchor_;
  double clock_anchor_s_ = 0.0;
  std::int64_t lag_events_ = 0;  // times the loop fell behind real time and re-anchored

  // Measured over the last ~second of wall time.
  ros::WallTime window_start_;
  double window_clock_s_ = 0.0;
  std::int64_t window_outer_steps_ = 0;
  std::int64_t window_steps_ = 0;
  double measured_rtf_ = 0.0;
  double outer_step_rate_hz_ = 0.0;
  double step_rate_hz_ = 0.0;
  std::int64_t outer_steps_ = 0;
  int last_substeps_ = 1;

  ros::WallTime next_state_, next_markers_, next_interaction_, next_diagnostics_, next_clock_;
};

}  // namespace ros_layer
}  // namespace mass_spring_sim
