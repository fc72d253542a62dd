// mass_spring_node: the thin ROS class around a World. Parameters in, commands in, messages out;
// no physics here.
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
#include "mass_spring_sim/core/world.h"
#include "mass_spring_sim/ros/commands.h"
#include "mass_spring_sim/ros/file_access.h"
#include "mass_spring_sim/ros/interaction.h"
#include "mass_spring_sim/ros/markers.h"
#include "mass_spring_sim/ros/output_thread.h"
#include "mass_spring_sim/ros/params.h"
#include "mass_spring_sim/ros/snapshot.h"
#include "mass_spring_sim/ros/state_message.h"
#include "mass_spring_sim/ros/tuning.h"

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
  // Loads and builds the scene in `file` (a resolved file name, no package://), within the
  // ~max_nodes / ~max_springs limits; `world` is only set on success. `path` is the name given
  // by the user, for messages.
  Status load_world(const std::string& path, const std::string& file,
                    std::unique_ptr<World>* world) const;
  // The allowed directories of ~load_scene: ~scene_dirs (or its default) and the directory of
  // `start_scene`, the file the node started with.
  Status init_scene_access(const std::string& start_scene);
  void swap_in(std::unique_ptr<World> world, const std::string& path);

  // One outer step of ~outer_step simulated seconds, split in substeps. Returns false if the
  // world reported an instability (it rolled back itself).
  bool outer_step();
  // After a step that failed: World::recover(), an "instability" event, counted in diagnostics.
  void recover();
  // Torn springs of the last step as a "tear" event.
  void report_tears();
  // Obstacles with a frame_id and attached nodes follow their tf frames (looked up now).
  void follow_tf();
  bool lookup(const std::string& frame, Eigen::Isometry3d* pose, std::string* error) const;
  // Advertises ~reaction/<body>/pins and ~reaction/<body>/grab for the current scene.
  void advertise_reactions();
  void publish_reactions(const ros::Time& stamp);
  int substeps() const;
  // Pause and integrator switch, shared by ~pause, ~set_integrator and ~tuning: each publishes
  // its event and shows the new value on ~tuning.
  void set_paused(bool paused);
  Status switch_integrator(const std::string& name);
  // Applies a command and, when it was applied, publishes its event (`detail` for people).
  CommandResult execute(const Command& command, const std::string& detail = {});
  // ~tuning's changes: refused during a replay, else execute()d (so that they replay too).
  Status execute_tuning(const Command& command);
  // Every event goes out here, with the state hash after it. During a replay, an outcome
  // (instability, tear) is checked against the recording.
  void publish_event(Event event);

  // --- replay (~replay): the recorded ~events of a bag, applied at their step indices ---------
  // Reads the bag's mass_spring_sim/Event messages. Error: no such bag, or no events in it.
  Status open_replay(const std::string& bag);
  // Before each outer step: applies the recorded commands due at the world's step, in recorded
  // order, and checks the state hash after each against the recorded one. An outcome waits
  // until the replay produces it. At the end (or on divergence) the node pauses and says so.
  void replay_due();
  void replay_outcome(const Event& produced);
  void end_replay(const std::string& how);
  bool replaying() const { return replay_active_; }
  // Services that change the world refuse during a replay (it would no longer be one).
  bool refuse_during_replay(std::string* message) const;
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
  // called (the one place of that refusal).
  template <typename Req, typename Res>
  void serve(const char* name, bool (SimulationNode::*handler)(Req&, Res&),
             bool refused_during_replay) {
    boost::function<bool(Req&, Res&)> call = [this, handler, refused_during_replay](Req& req,
                                                                                   Res& res) {
      if (refused_during_replay && refuse_during_replay(&res.message)) {
        res.success = false;
        return true;
      }
      return (this->*handler)(req, res);
    };
    services_.push_back(pnh_.advertiseService<Req, Res>(name, call));
  }
  // The node's operations beside the world's commands, one each for its service and for a
  // replay: a reset (the World's kReset command, then the node's attachments and drag),
  // another scene, a state file. Each publishes its event; nothing changes on error.
  Status reset_world();
  Status load_scene(const std::string& path);
  Status load_state(const std::string& path);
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

  // Nodes grasped by a tf frame (~attach): node k of `nodes` is grabbed at
  // T_frame * offsets[k], offsets in the frame's coordinates [m], every loop iteration.
  struct Attachment {
    std::string body;
    std::vector<int> nodes;  // local node indices
    std::vector<Eigen::Vector3d> offsets;
    std::string frame_id;
    double detach_force_n = 0.0;  // > 0: released when |group_load force| exceeds it
  };
  // Releases the attached nodes (of every attachment) that are in `nodes` of `body`, or all
  // of the body's when `nodes` is empty; returns the nodes released.
  std::vector<int> detach(const std::string& body, const std::vector<int>& nodes);
  // Whether local node `node` of `body` is grabbed now (a node cut since it was attached is not):
  // a release command of attached nodes holds only these, or it is refused whole.
  bool still_grabbed(const std::string& body, int node) const;

  ros::NodeHandle nh_;
  ros::NodeHandle pnh_;
  NodeParams params_;
  AllowedDirectories scene_access_{"~scene_dirs"};  // what ~load_scene may read
  AllowedDirectories state_access_{"~state_dir"};   // what ~save_state / ~load_state may use
  std::string state_dir_;
  std::string frame_id_;
  std::string scene_path_;

  std::unique_ptr<World> world_;
  std::shared_ptr<const MarkerBuilder> markers_;  // shared with queued marker frames
  std::unique_ptr<Interaction> interaction_;
  std::unique_ptr<Tuning> tuning_;  // ~tuning and ~tuning/<body> (dynamic_reconfigure)
  bool scene_fixed_dt_ = false;  // the scene fixed dt: keep it, substeps = outer / dt
  bool scene_changed_ = true;    // next marker array starts with DELETEALL
  bool paused_ = false;

  StatePublisher state_pub_;
  ros::Publisher markers_pub_;
  ros::Publisher events_pub_;
  ros::Publisher clock_pub_;
  std::vector<ros::ServiceServer> services_;
  tf2_ros::TransformBroadcaster tf_;
  std::unique_ptr<diagnostic_updater::Updater> diagnostics_;
  std::uint32_t event_seq_ = 0;

  tf2_ros::Buffer tf_buffer_;
  std::unique_ptr<tf2_ros::TransformListener> tf_listener_;
  std::vector<Attachment> attachments_;
  // Reaction publishers, per body: [0] pins, [1] grab.
  std::vector<std::vector<ros::Publisher>> reaction_pubs_;
  // Replay: the recorded events, the next one to consider, and whether one is being applied
  // now (the services called for it must not refuse).
  std::vector<Event> replay_events_;
  std::size_t replay_next_ = 0;
  std::size_t replay_applied_ = 0;
  bool replay_active_ = false;
  bool applying_recorded_ = false;
  std::int64_t recoveries_ = 0;
  std::string last_recovery_;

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

  // Last member: destroyed (stopped) first, before the publishers it uses.
  OutputThread output_;
};

}  // namespace ros_layer
}  // namespace mass_spring_sim
