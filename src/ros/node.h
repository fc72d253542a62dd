// mass_spring_node: the thin ROS adapter of a Session (core/session.h). Parameters in, requests
// in as Session operations, the Session's events and the world's state out as messages; no
// physics and no session logic here.
//
// Threading assumption: the World has ONE thread, the loop's. run() is a loop of
//   ros::spinOnce()  ->  apply queued commands  ->  one outer step  ->  publish  ->  pace
// Service and interactive-marker callbacks are only ever called from that ros::spinOnce() (the
// node uses the global callback queue, no AsyncSpinner, and the interactive-marker server has no
// spin thread), so every callback falls between two steps and the World needs no lock. This is
// only safe because callbacks run on the loop thread: adding a spinner thread would break it.
// Two other threads never touch the World: the tf2_ros::TransformListener's only fills
// tf_buffer_ (thread-safe), which the loop reads between steps; the output thread
// (output_thread.h) publishes ~state and builds and publishes ~markers from copies that the
// loop hands it ("publish" above is that copy).
#pragma once

#include <diagnostic_updater/diagnostic_updater.h>
#include <ros/ros.h>
#include <std_srvs/SetBool.h>
#include <std_srvs/Trigger.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_broadcaster.h>
#include <tf2_ros/transform_listener.h>
#include <visualization_msgs/MarkerArray.h>

#include <Eigen/Geometry>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "mass_spring_sim/Attach.h"
#include "mass_spring_sim/Cut.h"
#include "mass_spring_sim/Detach.h"
#include "mass_spring_sim/Grab.h"
#include "mass_spring_sim/LoadScene.h"
#include "mass_spring_sim/LoadState.h"
#include "mass_spring_sim/NearestNode.h"
#include "mass_spring_sim/Pin.h"
#include "mass_spring_sim/Release.h"
#include "mass_spring_sim/SaveState.h"
#include "mass_spring_sim/SetIntegrator.h"
#include "mass_spring_sim/Step.h"
#include "mass_spring_sim/core/session.h"
#include "mass_spring_sim/core/world.h"
#include "file_access.h"
#include "interaction.h"
#include "latency.h"
#include "markers.h"
#include "output_thread.h"
#include "params.h"
#include "snapshot.h"
#include "state_message.h"
#include "tuning.h"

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
  const World& world() const { return session_->world(); }
  // The kernels' instruction-set level: MASS_SPRING_SIM_ISA checked, then ~isa applied. Error:
  // a level that is none or that the CPU lacks, named.
  Status init_isa() const;
  // The Session's hooks: events out, observers of the world rebuilt, the access rules of files.
  SessionHooks session_hooks();
  // The allowed directories of ~load_scene: ~scene_dirs (or its default) and the directory of
  // `start_scene`, the file the node started with.
  Status init_scene_access(const std::string& start_scene);
  // ~load_scene's path -> the file it may read (package:// resolved, ~scene_dirs and
  // ~max_scene_bytes checked).
  Status scene_file(const std::string& path, std::string* file) const;
  // After the Session replaced or reset its world: markers, interaction, tuning, reactions.
  void world_changed(WorldChange change);

  // One outer step of ~outer_step simulated seconds (Session::outer_step), with the node's
  // clock and rates. Returns false if the world reported an instability (it rolled back).
  bool outer_step();
  // Obstacles with a frame_id and attached nodes follow their tf frames (looked up now).
  void follow_tf();
  // The Interaction with ~drag_mode; with paper its camera is ~camera_frame (tf).
  void init_interaction();
  bool lookup(const std::string& frame, Eigen::Isometry3d* pose, std::string* error) const;
  // Advertises ~reaction/<body>/pins, ~reaction/<body>/grab and ~reaction/<body>/<obstacle>
  // (contact) for the current scene.
  void advertise_reactions();
  // Returns the messages published (none without subscribers).
  int publish_reactions(const ros::Time& stamp);
  // A finite wrench on `pub`; a non-finite one is not published.
  static void publish_wrench(ros::Publisher& pub, const ros::Time& stamp, const std::string& frame,
                             const Eigen::Vector3d& force, const Eigen::Vector3d& moment);
  // Pause and integrator switch, shared by ~pause, ~set_integrator and ~tuning: each shows the
  // new value on ~tuning.
  void set_paused(bool paused);
  Status switch_integrator(const std::string& name);
  // Every event of the Session goes out here, on ~events.
  void publish_event(const SessionEvent& event);

  // ~replay: the recorded ~events of a bag, given to the Session. Error: no such bag, or no
  // events in it.
  Status open_replay(const std::string& bag);
  // ~state_dir (or its default) into state_access_.
  Status init_state_access();
  // The file of a ~save_state / ~load_state request: a name inside ~state_dir, or a path that
  // resolves inside it (state_access_); for reading, at most this scene's state file size.
  Status state_path(const std::string& request, bool write, std::string* file) const;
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
  // Advertises ~<name> with `handler`. With `refused_during_replay`, a request that comes while a
  // replay runs is answered success = false with the replay's message, and `handler` is not
  // called (the Session refuses its live operations then too; ~step is the node's).
  template <typename Req, typename Res>
  void serve(const char* name, bool (SimulationNode::*handler)(Req&, Res&),
             bool refused_during_replay) {
    boost::function<bool(Req&, Res&)> call = [this, handler, refused_during_replay](Req& req,
                                                                                    Res& res) {
      if (refused_during_replay) {
        if (Status st = session_->refused_during_replay(); !st) {
          res.success = false;
          res.message = st.message;
          return true;
        }
      }
      return (this->*handler)(req, res);
    };
    services_.push_back(pnh_.advertiseService<Req, Res>(name, call));
  }
  bool on_pin(Pin::Request& req, Pin::Response& res);
  bool on_grab(Grab::Request& req, Grab::Response& res);
  bool on_release(Release::Request& req, Release::Response& res);
  bool on_cut(Cut::Request& req, Cut::Response& res);
  bool on_nearest_node(NearestNode::Request& req, NearestNode::Response& res);
  bool on_step(Step::Request& req, Step::Response& res);
  bool on_load_scene(LoadScene::Request& req, LoadScene::Response& res);
  bool on_reset(std_srvs::Trigger::Request& req, std_srvs::Trigger::Response& res);
  bool on_pause(std_srvs::SetBool::Request& req, std_srvs::SetBool::Response& res);
  bool on_set_integrator(SetIntegrator::Request& req, SetIntegrator::Response& res);
  bool on_attach(Attach::Request& req, Attach::Response& res);
  bool on_detach(Detach::Request& req, Detach::Response& res);
  bool on_save_state(SaveState::Request& req, SaveState::Response& res);
  bool on_load_state(LoadState::Request& req, LoadState::Response& res);

  ros::NodeHandle nh_;
  ros::NodeHandle pnh_;
  NodeParams params_;
  AllowedDirectories scene_access_{"~scene_dirs"};  // what ~load_scene may read
  AllowedDirectories state_access_{"~state_dir"};   // what ~save_state / ~load_state may use
  std::string state_dir_;
  std::string frame_id_;

  std::unique_ptr<Session> session_;              // the world, attachments, pause, replay
  std::shared_ptr<const MarkerBuilder> markers_;  // shared with queued marker frames
  std::unique_ptr<Interaction> interaction_;
  std::unique_ptr<Tuning> tuning_;  // ~tuning and ~tuning/<body> (dynamic_reconfigure)
  bool scene_changed_ = true;       // next marker array starts with DELETEALL
  MarkerDetail marker_detail_;      // what the markers of this scene draw, and why

  StatePublisher state_pub_;
  ros::Publisher markers_pub_;
  ros::Publisher events_pub_;
  ros::Publisher clock_pub_;
  std::vector<ros::ServiceServer> services_;
  tf2_ros::TransformBroadcaster tf_;
  std::unique_ptr<diagnostic_updater::Updater> diagnostics_;

  tf2_ros::Buffer tf_buffer_;
  std::unique_ptr<tf2_ros::TransformListener> tf_listener_;
  // Reaction publishers, per body: [0] pins, [1] grab, [2 + k] contact with obstacle k.
  std::vector<std::vector<ros::Publisher>> reaction_pubs_;

  // Simulated clock [s] of this node: clock_start + every simulated second so far. Monotone
  // (reset and load_scene do not turn it back), it drives /clock and the stamps.
  double clock_s_ = 0.0;
  ros::Time last_tf_stamp_;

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
  ros::WallTime next_reactions_;
  // With ~reaction_rate: when the last outer step ended, and the latency from there to the
  // reactions handed to roscpp, and the reaction rounds published in the window.
  ros::WallTime step_end_;
  LatencyWindow reaction_latency_;
  std::int64_t reaction_rounds_ = 0, window_reaction_rounds_ = 0;
  double reaction_rate_measured_hz_ = 0.0;
  // Serialised bytes a second of ~state and of the markers, over the last window.
  std::int64_t window_state_bytes_ = 0, window_marker_bytes_ = 0;
  double state_bytes_per_s_ = 0.0, marker_bytes_per_s_ = 0.0;

  // Last member: destroyed (stopped) first, before the publishers it uses.
  OutputThread output_;
};

}  // namespace ros_layer
}  // namespace mass_spring_sim
