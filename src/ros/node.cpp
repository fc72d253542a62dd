#include "node.h"

#include <geometry_msgs/TransformStamped.h>
#include <geometry_msgs/WrenchStamped.h>
#include <rosgraph_msgs/Clock.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>

#include "mass_spring_sim/core/isa.h"
#include "mass_spring_sim/core/scene.h"
#include "conversions.h"
#include "obstacle_markers.h"
#include "shutdown.h"

namespace mass_spring_sim {
namespace ros_layer {

namespace {

// A loop that falls this far behind real time re-anchors instead of sprinting to catch up:
// the physics never changes to keep up, only the real-time factor drops.
constexpr double kMaxLagS = 0.1;
// Paused, the loop still serves callbacks and publishes at this period [s].
constexpr double kPausedSleepS = 0.002;
// Longest single sleep of the pacing [s]: a shutdown request is seen within it even at a tiny
// real-time factor.
constexpr double kMaxSleepS = 0.05;
constexpr std::uint32_t kEventQueue = 10000;
ros::WallDuration period(double rate_hz) { return ros::WallDuration(1.0 / rate_hz); }

// Next due time of a periodic output: one period on, or from now if we fell behind.
ros::WallTime next_due(const ros::WallTime& due, const ros::WallTime& now, double rate_hz) {
  const ros::WallTime next = due + period(rate_hz);
  return next < now ? now + period(rate_hz) : next;
}

}  // namespace

SimulationNode::SimulationNode(const ros::NodeHandle& nh, const ros::NodeHandle& pnh)
    : nh_(nh), pnh_(pnh) {}

Status SimulationNode::init() {
  params_ = read_params(pnh_);
  if (Status st = params_.validate(); !st) return st;
  if (Status st = init_isa(); !st) return st;

  const std::string scene_path =
      params_.scene_path.empty() ? default_scene_path() : params_.scene_path;
  // The start scene is configuration (whoever set ~scene chose it): not checked against
  // ~scene_dirs, but within the size limits like every scene.
  const std::string start_file = resolve_path(scene_path);
  if (start_file.empty()) return Status::error("~scene: '" + scene_path + "': unknown package");
  SceneLimits limits;
  limits.max_nodes = params_.max_nodes;
  limits.max_springs = params_.max_springs;
  std::unique_ptr<World> start_world;
  if (Status st = build_world(scene_path, start_file, limits, &start_world); !st) return st;
  if (Status st = init_scene_access(start_file); !st) return st;
  if (Status st = init_state_access(); !st) return st;

  state_pub_.advertise(pnh_, "state", 100);
  markers_pub_ = pnh_.advertise<visualization_msgs::MarkerArray>("markers", 2);
  // A replay at real_time_factor 0 (or a fast tf) publishes bursts of events: a deep queue, so
  // that a recorder keeps every one (a few hundred bytes each).
  events_pub_ = pnh_.advertise<Event>("events", kEventQueue);
  if (params_.publish_clock) clock_pub_ = nh_.advertise<rosgraph_msgs::Clock>("/clock", 10);
  init_interaction();
  tf_listener_ = std::make_unique<tf2_ros::TransformListener>(tf_buffer_, nh_);
  Tuning::Hooks hooks;
  hooks.paused = [this] { return session_->paused(); };
  hooks.set_paused = [this](bool paused) { set_paused(paused); };
  hooks.set_integrator = [this](const std::string& name) { return switch_integrator(name); };
  hooks.execute = [this](const Command& c) { return session_->execute(c).status; };
  tuning_ = std::make_unique<Tuning>(pnh_, std::move(hooks));
  session_ = std::make_unique<Session>(std::move(start_world), scene_path, limits, session_hooks(),
                                       params_.start_paused);
  world_changed(WorldChange::kScene);

  // The services that change the world are refused while a replay runs (it takes its commands
  // from the recording only); the queries and pause are served.
  constexpr bool kRefused = true, kServed = false;
  serve("pin", &SimulationNode::on_pin, kRefused);
  serve("grab", &SimulationNode::on_grab, kRefused);
  serve("release", &SimulationNode::on_release, kRefused);
  serve("cut", &SimulationNode::on_cut, kRefused);
  serve("nearest_node", &SimulationNode::on_nearest_node, kServed);
  serve("step", &SimulationNode::on_step, kRefused);
  serve("load_scene", &SimulationNode::on_load_scene, kRefused);
  serve("reset", &SimulationNode::on_reset, kRefused);
  serve("pause", &SimulationNode::on_pause, kServed);
  serve("set_integrator", &SimulationNode::on_set_integrator, kRefused);
  serve("attach", &SimulationNode::on_attach, kRefused);
  serve("detach", &SimulationNode::on_detach, kRefused);
  serve("save_state", &SimulationNode::on_save_state, kServed);
  serve("load_state", &SimulationNode::on_load_state, kRefused);
  if (!params_.replay_bag.empty()) {
    if (Status st = open_replay(params_.replay_bag); !st) return st;
  }

  diagnostics_ = std::make_unique<diagnostic_updater::Updater>(nh_, pnh_);
  diagnostics_->setHardwareID("mass_spring_sim");
  diagnostics_->add("simulation", this, &SimulationNode::diagnose);

  clock_s_ = params_.clock_start_s;
  publish_clock();
  ROS_INFO(
      "mass_spring_node: scene '%s', frame '%s', %zu bodies, %d nodes, outer step %g s, "
      "%d substeps%s",
      scene_path.c_str(), frame_id_.c_str(), world().model().bodies.size(),
      world().model().node_count(), params_.outer_step_s, session_->substeps(params_.outer_step_s),
      session_->paused() ? ", paused" : "");
  return Status::success();
}

Status SimulationNode::init_isa() const {
  // MASS_SPRING_SIM_ISA first (a bad one stops the node, naming it), then ~isa.
  try {
    isa_level();
  } catch (const IsaError& e) {
    return Status::error(e.what());
  }
  if (params_.isa.empty()) return Status::success();
  IsaLevel level = IsaLevel::kBaseline;
  std::string error;
  if (!choose_isa_level(params_.isa.c_str(), IsaLevel::kAvx512, &level, &error)) {
    return Status::error("~isa: '" + params_.isa +
                         "': no such level (expected baseline, avx2 or avx512)");
  }
  if (!set_isa_level(level, &error)) return Status::error("~isa: '" + params_.isa + "': " + error);
  ROS_INFO("mass_spring_node: kernels at instruction-set level %s (~isa)", isa_level_name());
  return Status::success();
}

SessionHooks SimulationNode::session_hooks() {
  SessionHooks hooks;
  hooks.event = [this](const SessionEvent& e) { publish_event(e); };
  hooks.world_changed = [this](WorldChange change) { world_changed(change); };
  hooks.scene_file = [this](const std::string& path, std::string* file) {
    return scene_file(path, file);
  };
  hooks.state_file = [this](const std::string& path, bool write, std::string* file) {
    return state_path(path, write, file);
  };
  return hooks;
}

Status SimulationNode::init_scene_access(const std::string& start_scene) {
  if (params_.scene_dirs_set) {
    for (std::size_t k = 0; k < params_.scene_dirs.size(); ++k) {
      const std::string key = "~scene_dirs[" + std::to_string(k) + "]";
      const std::string dir = resolve_path(params_.scene_dirs[k]);
      if (dir.empty() && !params_.scene_dirs[k].empty())
        return Status::error(key + ": '" + params_.scene_dirs[k] + "': unknown package");
      if (Status st = scene_access_.add(dir, key); !st) return st;
    }
  } else if (Status st = scene_access_.add(default_scene_dir(), "~scene_dirs (default)"); !st) {
    ROS_WARN("%s; ~load_scene reads only from the start scene's directory", st.message.c_str());
  }
  std::error_code ec;
  const std::filesystem::path start = std::filesystem::absolute(start_scene, ec);
  if (ec) return Status::error("~scene: '" + start_scene + "': " + ec.message());
  return scene_access_.add(start.parent_path().string(), "~scene (its directory)");
}

Status SimulationNode::scene_file(const std::string& path, std::string* file) const {
  // Untrusted path: resolved (package://), checked against ~scene_dirs and ~max_scene_bytes,
  // then only the canonical file is opened.
  const std::string resolved = resolve_path(path);
  if (resolved.empty()) return Status::error("path: '" + path + "': unknown package");
  return scene_access_.check_read(resolved, static_cast<std::uintmax_t>(params_.max_scene_bytes),
                                  "~max_scene_bytes", file);
}

void SimulationNode::world_changed(WorldChange change) {
  // The interaction layer observes the world and markers_: pointed at the new ones before
  // anything else runs (nothing else runs: single thread). It drops a drag in progress.
  if (change == WorldChange::kScene) {
    frame_id_ = params_.frame_id.empty() ? world().model().settings.frame_id : params_.frame_id;
    MarkerStyle style;
    style.strain_color_scale = params_.strain_color_scale;
    marker_detail_ = marker_detail(params_, world().model().node_count());
    style.springs = marker_detail_.springs;
    style.nodes = marker_detail_.nodes;
    style.contacts = params_.marker_contacts;
    markers_ = std::make_shared<const MarkerBuilder>(world().model(), style);
    tuning_->set_world(world());  // one ~tuning/<body> per body; the new scene's values shown
    last_substeps_ = session_->substeps(params_.outer_step_s);
    advertise_reactions();
  }
  interaction_->set_world(world(), *markers_, frame_id_);
  if (change != WorldChange::kReset) scene_changed_ = true;
}

bool SimulationNode::outer_step() {
  const OuterStep r =
      session_->outer_step(params_.outer_step_s, [] { return shutdown_requested(); });
  if (!r.error.empty()) ROS_ERROR_THROTTLE(5.0, "%s", r.error.c_str());
  last_substeps_ = r.substeps;
  clock_s_ += r.advanced_s;
  ++outer_steps_;
  window_steps_ += r.steps_taken;
  return !r.unstable;
}

void SimulationNode::init_interaction() {
  interaction_ = std::make_unique<Interaction>(pnh_, params_.max_pin_handles);
  DragMode drag_mode = DragMode::kOffset;
  parse_drag_mode(params_.drag_mode, &drag_mode);  // validated in init()
  // Called by the server's callbacks, i.e. on the loop thread; tf_buffer_ is thread-safe.
  interaction_->set_drag_mode(drag_mode, [this](Eigen::Vector3d* eye) {
    Eigen::Isometry3d pose;
    if (!lookup(params_.camera_frame, &pose, nullptr)) return false;
    *eye = pose.translation();
    return true;
  });
}

bool SimulationNode::lookup(const std::string& frame, Eigen::Isometry3d* pose,
                            std::string* error) const {
  geometry_msgs::TransformStamped t;
  try {
    t = tf_buffer_.lookupTransform(frame_id_, frame, ros::Time(0));  // latest available
  } catch (const tf2::TransformException& e) {
    if (error) *error = "frame '" + frame + "' not available in '" + frame_id_ + "': " + e.what();
    return false;
  }
  const auto& r = t.transform.rotation;
  const auto& p = t.transform.translation;
  Eigen::Quaterniond q(r.w, r.x, r.y, r.z);
  if (!(q.norm() > 0.0)) {
    if (error) *error = "frame '" + frame + "': zero quaternion";
    return false;
  }
  pose->setIdentity();
  pose->linear() = q.normalized().toRotationMatrix();
  pose->translation() = Eigen::Vector3d(p.x, p.y, p.z);
  if (!pose->matrix().allFinite()) {
    if (error) *error = "frame '" + frame + "': not finite";
    return false;
  }
  if (Status st = check_position(pose->translation(), "frame '" + frame + "'"); !st) {
    if (error) *error = st.message;
    return false;
  }
  return true;
}

void SimulationNode::follow_tf() {
  const FrameLookup lookup = [this](const std::string& frame, Eigen::Isometry3d* pose,
                                    std::string* error) {
    return this->lookup(frame, pose, error);
  };
  for (const std::string& warning : session_->follow(lookup))
    ROS_WARN_THROTTLE(5.0, "%s", warning.c_str());
}

void SimulationNode::advertise_reactions() {
  // Per body: [0] pins, [1] grab, then one per obstacle (its contact load), then with body
  // contact between bodies one per body (what this body puts on it; its own slot unused). A
  // topic whose name ROS refuses, or one named like an earlier one, stays unadvertised, with a
  // warning.
  reaction_pubs_.clear();
  const Model& model = world().model();
  const bool bodies = model.settings.contact.bodies && model.bodies.size() > 1;
  for (const Body& body : model.bodies) {
    std::vector<std::string> names{"pins", "grab"};
    for (const Obstacle& o : model.obstacles) names.push_back(o.name);
    if (bodies)
      for (const Body& other : model.bodies) names.push_back(other.name);
    std::vector<ros::Publisher> pubs(names.size());
    for (std::size_t k = 0; k < names.size(); ++k) {
      const std::string topic = "reaction/" + body.name + "/" + names[k];
      const std::size_t first_body = 2 + model.obstacles.size();
      if (k >= first_body && &model.bodies[k - first_body] == &body) continue;  // its own slot
      if (k >= 2 && std::find(names.begin(), names.begin() + static_cast<long>(k), names[k]) !=
                        names.begin() + static_cast<long>(k)) {
        ROS_WARN("no contact reaction topic '%s' for '%s' of '%s': the name is taken by an earlier "
                 "reaction", names[k].c_str(), k < first_body ? "obstacle" : "body",
                 body.name.c_str());
        continue;
      }
      try {
        pubs[k] = pnh_.advertise<geometry_msgs::WrenchStamped>(topic, 10);
      } catch (const ros::InvalidNameException& e) {
        ROS_WARN("no reaction topic '%s': %s", topic.c_str(), e.what());
      }
    }
    reaction_pubs_.push_back(pubs);
  }
}

void SimulationNode::publish_wrench(ros::Publisher& pub, const ros::Time& stamp,
                                    const std::string& frame, const Eigen::Vector3d& force,
                                    const Eigen::Vector3d& moment) {
  if (!force.allFinite() || !moment.allFinite()) return;
  geometry_msgs::WrenchStamped w;
  w.header.stamp = stamp;
  w.header.frame_id = frame;
  w.wrench.force = to_vector3(force);
  w.wrench.torque = to_vector3(moment);
  pub.publish(w);
}

int SimulationNode::publish_reactions(const ros::Time& stamp) {
  // The load of each group on its supports (World::group_load): force [N] and the moment about
  // the group's centroid [N m], in the node frame; the contact load on each obstacle
  // (World::contact_load, the last step's) about the obstacle frame's origin, in that frame
  // when the obstacle follows one; the load on each other body (World::body_load) about the
  // origin of the node frame. Only computed while someone subscribes.
  const Model& model = world().model();
  const State& s = world().state();
  int published = 0;
  for (std::size_t b = 0; b < reaction_pubs_.size() && b < model.bodies.size(); ++b) {
    const Body& body = model.bodies[b];
    for (std::size_t kind = 0; kind < reaction_pubs_[b].size(); ++kind) {
      ros::Publisher& pub = reaction_pubs_[b][kind];
      if (!pub || pub.getNumSubscribers() == 0) continue;
      if (kind >= 2 + model.obstacles.size()) {
        const auto other = static_cast<int>(kind - 2 - model.obstacles.size());
        const ContactLoad load = world().body_load(static_cast<int>(b), other);
        publish_wrench(pub, stamp, frame_id_, load.force, load.moment);
        ++published;
        continue;
      }
      if (kind >= 2) {
        const std::size_t k = kind - 2;
        const ContactLoad load = world().contact_load(static_cast<int>(b), static_cast<int>(k));
        const Obstacle& o = model.obstacles[k];
        const Eigen::Matrix3d to_frame =
            o.frame_id.empty()
                ? Eigen::Matrix3d::Identity()
                : Eigen::Matrix3d(world().obstacle_pose(static_cast<int>(k)).linear().transpose());
        publish_wrench(pub, stamp, o.frame_id.empty() ? frame_id_ : o.frame_id,
                       to_frame * load.force, to_frame * load.moment);
        ++published;
        continue;
      }
      std::vector<int> group;
      for (int n = 0; n < body.node_count; ++n) {
        const auto g = static_cast<std::size_t>(body.first_node + n);
        if (!s.alive[g]) continue;
        const bool grabbed = s.grabbed[g] != 0;
        if (kind == 0 ? (s.pinned[g] && !grabbed) : grabbed) group.push_back(n);
      }
      if (group.empty()) continue;
      Eigen::Vector3d force, moment, centroid;
      if (!world().group_load(body.name, group, &force, &moment, &centroid)) continue;
      publish_wrench(pub, stamp, frame_id_, force, moment);
      ++published;
    }
  }
  return published;
}

void SimulationNode::publish_event(const SessionEvent& e) {
  Event msg = to_message(e);
  msg.header.stamp = stamp_now();
  msg.header.frame_id = frame_id_;
  events_pub_.publish(msg);
  if (e.what == "instability") ROS_WARN("unstable step: %s", e.detail.c_str());
  if (e.what == "replay" && e.detail.rfind("replay done", 0) == 0) ROS_INFO("%s", e.detail.c_str());
  if (e.what == "replay" && e.detail.rfind("replay done", 0) != 0)
    ROS_ERROR("%s", e.detail.c_str());
}

ros::Time SimulationNode::stamp_now() const {
  return params_.publish_clock ? ros::Time(clock_s_) : ros::Time::now();
}

void SimulationNode::publish_clock() {
  if (!params_.publish_clock) return;
  rosgraph_msgs::Clock msg;
  msg.clock = ros::Time(clock_s_);
  clock_pub_.publish(msg);
}

void SimulationNode::publish_state(const ros::Time& stamp) {
  LoopInfo loop;
  loop.substeps = last_substeps_;
  loop.outer_step_s = params_.outer_step_s;
  loop.real_time_factor = measured_rtf_;
  loop.paused = session_->paused();
  // Copied here, serialised and sent on the output thread.
  if (!fill_snapshot(world(), loop, frame_id_, output_.state_slot())) {
    ROS_ERROR_THROTTLE(2.0, "state has non-finite values: not published");
    return;
  }
  output_.queue_state(stamp);
}

void SimulationNode::publish_markers(const ros::Time& stamp) {
  // Markers are only built while someone subscribes.
  if (markers_pub_.getNumSubscribers() == 0) return;
  // Copied here, built and sent on the output thread; skipped (and counted) while the previous
  // frame is still being built.
  MarkerFrame* frame = output_.marker_slot();
  if (frame == nullptr) return;
  frame->builder = markers_;
  capture(world(), frame->input, markers_->style());
  frame->frame_id = frame_id_;
  frame->stamp = stamp;
  frame->delete_all_first = scene_changed_;
  frame->extra.markers.clear();
  append_obstacle_markers(world(), frame_id_, stamp, frame->extra);
  scene_changed_ = false;
  output_.queue_markers();
}

void SimulationNode::publish_tf(const ros::Time& stamp) {
  // A frame per body at its centre of mass; never twice with one stamp (paused, sim clock).
  if (stamp <= last_tf_stamp_) return;
  std::vector<geometry_msgs::TransformStamped> transforms;
  const Model& model = world().model();
  for (int b = 0; b < static_cast<int>(model.bodies.size()); ++b) {
    const std::string& name = model.bodies[static_cast<std::size_t>(b)].name;
    if (name == frame_id_) continue;
    const Eigen::Vector3d com = world().body_center_of_mass(b);
    if (!com.allFinite()) continue;  // e.g. every node cut
    geometry_msgs::TransformStamped t;
    t.header.stamp = stamp;
    t.header.frame_id = frame_id_;
    t.child_frame_id = name;
    t.transform.translation = to_vector3(com);
    t.transform.rotation.w = 1.0;
    transforms.push_back(t);
  }
  if (!transforms.empty()) tf_.sendTransform(transforms);
  last_tf_stamp_ = stamp;
}

void SimulationNode::publish_outputs(const ros::WallTime& now) {
  const ros::Time stamp = stamp_now();
  // At their own rate first, so that nothing else published in this round delays them.
  if (params_.reaction_rate_hz > 0.0 && now >= next_reactions_) {
    if (publish_reactions(stamp) > 0 && !session_->paused()) {
      reaction_latency_.add((ros::WallTime::now() - step_end_).toSec());
      ++reaction_rounds_;
    }
    next_reactions_ = next_due(next_reactions_, now, params_.reaction_rate_hz);
  }
  if (params_.state_rate_hz > 0.0 && now >= next_state_) {
    publish_state(stamp);
    if (params_.reaction_rate_hz <= 0.0) publish_reactions(stamp);
    publish_tf(stamp);
    next_state_ = next_due(next_state_, now, params_.state_rate_hz);
  }
  if (params_.markers_rate_hz > 0.0 && now >= next_markers_) {
    publish_markers(stamp);
    next_markers_ = next_due(next_markers_, now, params_.markers_rate_hz);
  }
  if (params_.interaction_rate_hz > 0.0 && now >= next_interaction_) {
    interaction_->update();
    next_interaction_ = next_due(next_interaction_, now, params_.interaction_rate_hz);
  }
  if (now >= next_diagnostics_) {
    diagnostics_->force_update();
    next_diagnostics_ = next_due(next_diagnostics_, now, 1.0);
  }
}

void SimulationNode::measure(const ros::WallTime& now) {
  const double dt_wall = (now - window_start_).toSec();
  if (dt_wall < 1.0) return;
  measured_rtf_ = (clock_s_ - window_clock_s_) / dt_wall;
  outer_step_rate_hz_ = static_cast<double>(outer_steps_ - window_outer_steps_) / dt_wall;
  const std::int64_t state_bytes = output_.published_state_bytes();
  const std::int64_t marker_bytes = output_.published_marker_bytes();
  state_bytes_per_s_ = static_cast<double>(state_bytes - window_state_bytes_) / dt_wall;
  marker_bytes_per_s_ = static_cast<double>(marker_bytes - window_marker_bytes_) / dt_wall;
  window_state_bytes_ = state_bytes;
  window_marker_bytes_ = marker_bytes;
  reaction_rate_measured_hz_ =
      static_cast<double>(reaction_rounds_ - window_reaction_rounds_) / dt_wall;
  window_reaction_rounds_ = reaction_rounds_;
  step_rate_hz_ = static_cast<double>(window_steps_) / dt_wall;
  window_start_ = now;
  window_clock_s_ = clock_s_;
  window_outer_steps_ = outer_steps_;
  window_steps_ = 0;
}

void SimulationNode::pace() {
  if (session_->paused() || params_.real_time_factor <= 0.0) {
    if (session_->paused()) ros::WallDuration(kPausedSleepS).sleep();
    wall_anchor_ = ros::WallTime::now();
    clock_anchor_s_ = clock_s_;
    return;
  }
  const ros::WallTime due =
      wall_anchor_ + ros::WallDuration((clock_s_ - clock_anchor_s_) / params_.real_time_factor);
  ros::WallTime now = ros::WallTime::now();
  if (due > now) {
    // In slices, so that a shutdown request is noticed while waiting too.
    while (due > now && !shutdown_requested()) {
      std::min(due - now, ros::WallDuration(kMaxSleepS)).sleep();
      now = ros::WallTime::now();
    }
  } else if ((now - due).toSec() > kMaxLagS) {
    ++lag_events_;
    ROS_WARN_THROTTLE(5.0,
                      "cannot keep up with real_time_factor %.2f (measured %.2f, %d substeps "
                      "per outer step); the physics is unchanged, only slower",
                      params_.real_time_factor, measured_rtf_, last_substeps_);
    wall_anchor_ = now;
    clock_anchor_s_ = clock_s_;
  }
}

void SimulationNode::run() {
  const ros::WallTime start = ros::WallTime::now();
  wall_anchor_ = window_start_ = start;
  clock_anchor_s_ = window_clock_s_ = clock_s_;
  next_state_ = next_markers_ = next_interaction_ = next_diagnostics_ = next_clock_ = start;
  next_reactions_ = step_end_ = start;
  output_.start(&state_pub_, &markers_pub_);
  while (!shutdown_requested()) {
    // Every callback (services, marker feedback, /clock) runs here, between two steps.
    ros::spinOnce();
    const std::vector<Command> commands = interaction_->take_commands();
    if (session_->replaying()) {
      // A replay takes its commands from the recording only (tf included). Paused, it waits
      // (~start_paused: subscribers and recorders connect first, ~pause false starts it).
      if (!commands.empty()) ROS_DEBUG("replaying: %zu interactions ignored", commands.size());
      if (!session_->paused()) session_->replay_due();
    } else {
      for (const Command& c : commands) {
        const CommandResult r = session_->execute(c);
        if (!r.status)
          ROS_DEBUG("interaction %s ignored: %s", command_name(c.type), r.status.message.c_str());
      }
      follow_tf();
    }
    if (!session_->paused()) {
      outer_step();
      step_end_ = ros::WallTime::now();
      publish_clock();
    } else {
      const ros::WallTime now = ros::WallTime::now();
      if (now >= next_clock_) {  // late subscribers still get the (frozen) time
        publish_clock();
        next_clock_ = now + ros::WallDuration(0.1);
      }
    }
    const ros::WallTime now = ros::WallTime::now();
    measure(now);
    publish_outputs(now);
    pace();
  }
  output_.stop();
}

void SimulationNode::diagnose(diagnostic_updater::DiagnosticStatusWrapper& stat) {
  const Diagnostics d = world().diagnostics();
  const double dt_cr = world().critical_time_step_s();
  const double ratio = std::isfinite(dt_cr) && dt_cr > 0.0 ? world().time_step_s() / dt_cr : 0.0;
  if (world().instability_events() > 0) {
    stat.summaryf(diagnostic_msgs::DiagnosticStatus::ERROR, "%d instability events",
                  world().instability_events());
  } else if (ratio > 1.0) {
    stat.summary(diagnostic_msgs::DiagnosticStatus::WARN, "time step above the critical step");
  } else if (!session_->paused() && params_.real_time_factor > 0.0 &&
             measured_rtf_ < 0.9 * params_.real_time_factor) {
    stat.summaryf(diagnostic_msgs::DiagnosticStatus::WARN,
                  "cannot keep up: real-time factor %.2f of %.2f", measured_rtf_,
                  params_.real_time_factor);
  } else {
    stat.summary(diagnostic_msgs::DiagnosticStatus::OK, session_->paused() ? "paused" : "running");
  }
  stat.add("scene", session_->scene_path());
  stat.add("paused", session_->paused());
  stat.add("integrator", integrator_name(world().integrator()));
  // Which step runs: a fast path of central difference (grid_kernel.h, lattice_kernel.h) or the
  // general one.
  stat.add("step path", world().step_path());
  stat.add("threads", world().threads());
  // The kernels' instruction-set level (core/isa.h): the CPU's best, ~isa or MASS_SPRING_SIM_ISA.
  stat.add("isa", isa_level_name());
  // Fewer than "threads" while the fast path measures one thread faster (grid_kernel.h).
  stat.add("threads in use", world().threads_in_use());
  stat.add("environment damping [1/s]", world().environment_damping_per_s());
  stat.add("safety factor", world().safety_factor());
  stat.add("last rejected tuning", tuning_->last_rejection());
  stat.add("simulated time [s]", d.time_s);
  stat.add("outer step rate [Hz]", outer_step_rate_hz_);
  if (params_.reaction_rate_hz > 0.0) {
    // From the end of an outer step to its reactions handed to roscpp, over the last samples.
    stat.add("reaction rate [Hz]", reaction_rate_measured_hz_);
    stat.add("reaction latency p50 [ms]", 1e3 * reaction_latency_.percentile(0.5));
    stat.add("reaction latency p99 [ms]", 1e3 * reaction_latency_.percentile(0.99));
    stat.add("reaction latency samples", static_cast<int>(reaction_latency_.count()));
  }
  stat.add("step rate [Hz]", step_rate_hz_);
  stat.add("real-time factor (measured)", measured_rtf_);
  stat.add("real-time factor (target)", params_.real_time_factor);
  stat.add("time step [s]", world().time_step_s());
  stat.add("critical time step [s]", dt_cr);
  stat.add("time step / critical", ratio);
  stat.add("substeps", last_substeps_);
  stat.add("instability events", world().instability_events());
  stat.add("recoveries", session_->recoveries());
  stat.add("last recovery", session_->last_recovery());
  stat.add("fell behind real time", lag_events_);
  stat.add("rejected feedback", interaction_->rejected_feedback());
  stat.add("states published", output_.published_states());
  stat.add("marker frames published", output_.published_marker_frames());
  stat.add("marker frames skipped (output thread busy)", output_.skipped_marker_frames());
  stat.add("marker detail", marker_detail_.why);
  stat.add("marker bytes per second", marker_bytes_per_s_);
  stat.add("state bytes per second", state_bytes_per_s_);
  stat.add("live nodes", d.live_nodes);
  stat.add("live springs", d.live_springs);
  stat.add("kinetic energy [J]", d.kinetic_energy_j);
  stat.add("potential energy [J]", d.potential_energy_j());
}

}  // namespace ros_layer
}  // namespace mass_spring_sim
