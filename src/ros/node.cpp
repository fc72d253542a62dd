#include "mass_spring_sim/ros/node.h"

#include <geometry_msgs/TransformStamped.h>
#include <geometry_msgs/WrenchStamped.h>
#include <rosgraph_msgs/Clock.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <sstream>

#include "mass_spring_sim/core/scene.h"
#include "mass_spring_sim/core/state_file.h"
#include "mass_spring_sim/ros/conversions.h"
#include "mass_spring_sim/ros/obstacle_markers.h"
#include "mass_spring_sim/ros/shutdown.h"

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

std::string join(const std::vector<int>& values) {
  std::string out;
  for (std::size_t k = 0; k < values.size(); ++k) out += (k ? "," : "") + std::to_string(values[k]);
  return out;
}

}  // namespace

SimulationNode::SimulationNode(const ros::NodeHandle& nh, const ros::NodeHandle& pnh)
    : nh_(nh), pnh_(pnh) {}

Status SimulationNode::init() {
  params_ = read_params(pnh_);
  if (Status st = params_.validate(); !st) return st;
  paused_ = params_.start_paused;

  scene_path_ = params_.scene_path.empty() ? default_scene_path() : params_.scene_path;
  // The start scene is configuration (whoever set ~scene chose it): not checked against
  // ~scene_dirs, but within the size limits like every scene.
  const std::string start_file = resolve_path(scene_path_);
  if (start_file.empty()) return Status::error("~scene: '" + scene_path_ + "': unknown package");
  std::unique_ptr<World> world;
  if (Status st = load_world(scene_path_, start_file, &world); !st) return st;
  if (Status st = init_scene_access(start_file); !st) return st;
  if (Status st = init_state_access(); !st) return st;

  state_pub_.advertise(pnh_, "state", 100);
  markers_pub_ = pnh_.advertise<visualization_msgs::MarkerArray>("markers", 2);
  // A replay at real_time_factor 0 (or a fast tf) publishes bursts of events: a deep queue, so
  // that a recorder keeps every one (a few hundred bytes each).
  events_pub_ = pnh_.advertise<Event>("events", kEventQueue);
  if (params_.publish_clock) clock_pub_ = nh_.advertise<rosgraph_msgs::Clock>("/clock", 10);
  interaction_ = std::make_unique<Interaction>(pnh_, params_.max_pin_handles);
  tf_listener_ = std::make_unique<tf2_ros::TransformListener>(tf_buffer_, nh_);
  Tuning::Hooks hooks;
  hooks.paused = [this] { return paused_; };
  hooks.set_paused = [this](bool paused) { set_paused(paused); };
  hooks.set_integrator = [this](const std::string& name) {
    std::string why;
    if (refuse_during_replay(&why)) return Status::error(why);
    return switch_integrator(name);
  };
  hooks.execute = [this](const Command& c) { return execute_tuning(c); };
  tuning_ = std::make_unique<Tuning>(pnh_, std::move(hooks));
  swap_in(std::move(world), scene_path_);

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
  ROS_INFO("mass_spring_node: scene '%s', frame '%s', %zu bodies, %d nodes, outer step %g s, "
           "%d substeps%s",
           scene_path_.c_str(), frame_id_.c_str(), world_->model().bodies.size(),
           world_->model().node_count(), params_.outer_step_s, substeps(),
           paused_ ? ", paused" : "");
  return Status::success();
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

Status SimulationNode::load_world(const std::string& path, const std::string& file,
                                  std::unique_ptr<World>* world) const {
  SceneLimits limits;
  limits.max_nodes = params_.max_nodes;
  limits.max_springs = params_.max_springs;
  try {
    Model model = build_model(load_scene_file(file), limits);
    *world = std::make_unique<World>(std::move(model));
  } catch (const SceneError& e) {
    return Status::error(e.what());
  } catch (const std::exception& e) {
    return Status::error("scene '" + path + "': " + e.what());
  }
  if ((*world)->model().bodies.empty()) {
    world->reset();
    return Status::error("scene '" + path + "': has no bodies");
  }
  return Status::success();
}

void SimulationNode::swap_in(std::unique_ptr<World> world, const std::string& path) {
  // Order matters: the interaction layer observes world_ and markers_, so it is pointed at the
  // new ones before anything else runs (nothing else runs: single thread).
  world_ = std::move(world);
  scene_path_ = path;
  frame_id_ = params_.frame_id.empty() ? world_->model().settings.frame_id : params_.frame_id;
  scene_fixed_dt_ = !world_->time_step_auto();
  MarkerStyle style;
  style.strain_color_scale = params_.strain_color_scale;
  style.springs = params_.marker_springs;
  style.nodes = params_.marker_nodes;
  markers_ = std::make_shared<const MarkerBuilder>(world_->model(), style);
  interaction_->set_world(*world_, *markers_, frame_id_);
  tuning_->set_world(*world_);  // one ~tuning/<body> per body; the new scene's values shown
  scene_changed_ = true;
  last_substeps_ = substeps();
  attachments_.clear();  // the new world has nothing grabbed
  advertise_reactions();
}

int SimulationNode::substeps() const {
  if (scene_fixed_dt_) {
    const double n = std::round(params_.outer_step_s / world_->time_step_s());
    return std::max(1, static_cast<int>(std::min(n, 1e6)));
  }
  return world_->substeps_for(params_.outer_step_s);
}

bool SimulationNode::outer_step() {
  const int n = substeps();
  if (!scene_fixed_dt_) {
    // n steps of outer/n each: simulated time advances by exactly the outer step, and the step
    // stays below safety_factor * dt_cr (the core picks n). set_time_step restarts the scheme
    // (Eq. 6) only when dt actually changes (after a pin, cut or reset).
    const double dt = params_.outer_step_s / n;
    if (std::abs(world_->time_step_s() - dt) > 1e-12 * dt) {
      std::string warning;
      if (Status st = world_->set_time_step(dt, &warning); !st)
        ROS_ERROR_THROTTLE(5.0, "set_time_step(%g): %s", dt, st.message.c_str());
    }
  }
  last_substeps_ = n;
  const double t0 = world_->state().time_s;
  // The substeps in pieces up to the next blow-up check (at most 32 steps, one batch of the
  // world: World::step_n), so that a shutdown request (SIGINT) ends even an outer step of many
  // thousands of substeps within a piece; the outer step is then left unfinished.
  int good = 0;
  bool unstable = false;
  while (good < n && !shutdown_requested()) {
    const int piece = std::min(n - good, world_->steps_to_check());
    const int done = world_->step_n(piece);
    good += done;
    if (done < piece) {
      unstable = true;
      break;
    }
  }
  const double advanced = world_->state().time_s - t0;
  if (advanced > 0.0 && std::isfinite(advanced)) clock_s_ += advanced;
  ++outer_steps_;
  window_steps_ += good;
  report_tears();
  if (unstable) {
    ROS_WARN_THROTTLE(2.0, "unstable step at t = %.4f s (%s); rolled back, %d events so far",
                      world_->instability().time_s, world_->instability().reason.c_str(),
                      world_->instability_events());
    recover();
    return false;
  }
  return true;
}

void SimulationNode::recover() {
  const std::string reason = world_->instability().reason;
  last_recovery_ = world_->recover();
  ++recoveries_;
  // recover() made the world's step automatic (and smaller): the loop follows it from now on,
  // n substeps of outer_step / n each, below the recovered automatic step.
  scene_fixed_dt_ = false;
  ROS_WARN("%s: %s", reason.c_str(), last_recovery_.c_str());
  publish_event(make_event(*world_, "instability", reason + "; " + last_recovery_));
}

void SimulationNode::report_tears() {
  const std::vector<int> torn = world_->take_torn_springs();
  if (torn.empty()) return;
  // Model spring indices; the markers drop them at the next build (active springs only).
  publish_event(make_event(*world_, "tear", "springs=" + join(torn)));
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
  // Every change tf makes goes through execute(), so it is on ~events like any other command;
  // only when the pose really changed (tf runs at its own rate): a still frame costs no event.
  Eigen::Isometry3d pose;
  std::string error;
  const std::vector<Obstacle>& obstacles = world_->model().obstacles;
  for (std::size_t k = 0; k < obstacles.size(); ++k) {
    const Obstacle& o = obstacles[k];
    if (o.frame_id.empty()) continue;
    if (!lookup(o.frame_id, &pose, &error)) {
      ROS_WARN_THROTTLE(5.0, "obstacle '%s' stays where it is: %s", o.name.c_str(), error.c_str());
      continue;
    }
    if (pose.matrix() == world_->obstacle_poses()[k].matrix()) continue;
    Command c;
    c.type = Command::Type::kObstaclePose;
    c.name = o.name;
    c.pose = pose;
    execute(c, "follows '" + o.frame_id + "'");
  }
  for (std::size_t a = 0; a < attachments_.size();) {
    Attachment& at = attachments_[a];
    // A node cut since it was attached leaves the attachment.
    for (std::size_t k = 0; k < at.nodes.size();) {
      int g = 0;
      if (world_->resolve(at.body, at.nodes[k], &g) &&
          world_->state().alive[static_cast<std::size_t>(g)]) {
        ++k;
      } else {
        at.nodes.erase(at.nodes.begin() + static_cast<std::ptrdiff_t>(k));
        at.offsets.erase(at.offsets.begin() + static_cast<std::ptrdiff_t>(k));
      }
    }
    if (at.nodes.empty()) {
      attachments_.erase(attachments_.begin() + static_cast<std::ptrdiff_t>(a));
      continue;
    }
    if (lookup(at.frame_id, &pose, &error)) {
      Command c{Command::Type::kGrab, at.body, at.nodes, {}};
      bool moved = false;
      for (std::size_t k = 0; k < at.nodes.size(); ++k) {
        int g = 0;
        world_->resolve(at.body, at.nodes[k], &g);
        c.positions.push_back(pose * at.offsets[k]);
        moved = moved || c.positions.back() != world_->state().target.col(g) ||
                !world_->state().grabbed[static_cast<std::size_t>(g)];
      }
      if (moved) execute(c, "follows '" + at.frame_id + "'");
    } else {
      ROS_WARN_THROTTLE(5.0, "attached nodes of '%s' hold still: %s", at.body.c_str(),
                        error.c_str());
    }
    Eigen::Vector3d force;
    if (at.detach_force_n > 0.0 &&
        world_->group_load(at.body, at.nodes, &force, nullptr, nullptr) &&
        force.norm() > at.detach_force_n) {
      // On ~events as "detach" (a replay releases the nodes at this step): the nodes still
      // grabbed (still_grabbed).
      Command release{Command::Type::kRelease, at.body, {}, {}};
      for (int node : at.nodes) {
        if (still_grabbed(at.body, node)) release.nodes.push_back(node);
      }
      const CommandResult r = apply(*world_, release);
      Event e = make_event(*world_, release, r);
      e.what = "detach";
      e.detail = "detach_force exceeded: |f| = " + std::to_string(force.norm()) + " N > " +
                 std::to_string(at.detach_force_n) + " N";
      if (r.status) publish_event(e);
      attachments_.erase(attachments_.begin() + static_cast<std::ptrdiff_t>(a));
      continue;
    }
    ++a;
  }
}

void SimulationNode::advertise_reactions() {
  reaction_pubs_.clear();
  for (const Body& body : world_->model().bodies) {
    std::vector<ros::Publisher> pubs;
    try {
      pubs.push_back(
          pnh_.advertise<geometry_msgs::WrenchStamped>("reaction/" + body.name + "/pins", 10));
      pubs.push_back(
          pnh_.advertise<geometry_msgs::WrenchStamped>("reaction/" + body.name + "/grab", 10));
    } catch (const ros::InvalidNameException& e) {
      ROS_WARN("no reaction topics for body '%s': %s", body.name.c_str(), e.what());
      pubs.clear();
    }
    reaction_pubs_.push_back(pubs);
  }
}

void SimulationNode::publish_reactions(const ros::Time& stamp) {
  // The load of each group on its supports (World::group_load): force [N] and the moment about
  // the group's centroid [N m], in the node frame. Only computed while someone subscribes.
  const Model& model = world_->model();
  const State& s = world_->state();
  for (std::size_t b = 0; b < reaction_pubs_.size() && b < model.bodies.size(); ++b) {
    const Body& body = model.bodies[b];
    for (std::size_t kind = 0; kind < reaction_pubs_[b].size(); ++kind) {
      ros::Publisher& pub = reaction_pubs_[b][kind];
      if (pub.getNumSubscribers() == 0) continue;
      std::vector<int> group;
      for (int n = 0; n < body.node_count; ++n) {
        const auto g = static_cast<std::size_t>(body.first_node + n);
        if (!s.alive[g]) continue;
        const bool grabbed = s.grabbed[g] != 0;
        if (kind == 0 ? (s.pinned[g] && !grabbed) : grabbed) group.push_back(n);
      }
      if (group.empty()) continue;
      Eigen::Vector3d force, moment, centroid;
      if (!world_->group_load(body.name, group, &force, &moment, &centroid)) continue;
      if (!force.allFinite() || !moment.allFinite()) continue;
      geometry_msgs::WrenchStamped w;
      w.header.stamp = stamp;
      w.header.frame_id = frame_id_;
      w.wrench.force = to_vector3(force);
      w.wrench.torque = to_vector3(moment);
      pub.publish(w);
    }
  }
}

CommandResult SimulationNode::execute(const Command& command, const std::string& detail) {
  // The event carries the step and time at which the command was applied (a reset moves the
  // world back to step 0: recorded after it, a replay found itself past the reset's step).
  const std::int64_t step = world_->state().step;
  const double time_s = world_->state().time_s;
  const CommandResult result = apply(*world_, command);
  if (result.status) {
    Event e = make_event(*world_, command, result);
    e.step = step;
    e.sim_time = time_s;
    if (!detail.empty()) e.detail = e.detail.empty() ? detail : e.detail + "; " + detail;
    publish_event(e);
  }
  return result;
}

void SimulationNode::publish_event(Event event) {
  event.header.seq = event_seq_++;
  event.header.stamp = stamp_now();
  event.header.frame_id = frame_id_;
  event.state_hash = world_->state_hash();
  events_pub_.publish(event);
  if (replay_active_ && (event.what == "instability" || event.what == "tear"))
    replay_outcome(event);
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
  loop.paused = paused_;
  // Copied here, serialised and sent on the output thread.
  if (!fill_snapshot(*world_, loop, frame_id_, output_.state_slot())) {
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
  capture(*world_, frame->input, markers_->style());
  frame->frame_id = frame_id_;
  frame->stamp = stamp;
  frame->delete_all_first = scene_changed_;
  frame->extra.markers.clear();
  append_obstacle_markers(*world_, frame_id_, stamp, frame->extra);
  scene_changed_ = false;
  output_.queue_markers();
}

void SimulationNode::publish_tf(const ros::Time& stamp) {
  // A frame per body at its centre of mass; never twice with one stamp (paused, sim clock).
  if (stamp <= last_tf_stamp_) return;
  std::vector<geometry_msgs::TransformStamped> transforms;
  const Model& model = world_->model();
  for (int b = 0; b < static_cast<int>(model.bodies.size()); ++b) {
    const std::string& name = model.bodies[static_cast<std::size_t>(b)].name;
    if (name == frame_id_) continue;
    const Eigen::Vector3d com = world_->body_center_of_mass(b);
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
  if (params_.state_rate_hz > 0.0 && now >= next_state_) {
    publish_state(stamp);
    publish_reactions(stamp);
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
  step_rate_hz_ = static_cast<double>(window_steps_) / dt_wall;
  window_start_ = now;
  window_clock_s_ = clock_s_;
  window_outer_steps_ = outer_steps_;
  window_steps_ = 0;
}

void SimulationNode::pace() {
  if (paused_ || params_.real_time_factor <= 0.0) {
    if (paused_) ros::WallDuration(kPausedSleepS).sleep();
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
    ROS_WARN_THROTTLE(5.0, "cannot keep up with real_time_factor %.2f (measured %.2f, %d substeps "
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
  output_.start(&state_pub_, &markers_pub_);
  while (!shutdown_requested()) {
    // Every callback (services, marker feedback, /clock) runs here, between two steps.
    ros::spinOnce();
    const std::vector<Command> commands = interaction_->take_commands();
    if (replay_active_) {
      // A replay takes its commands from the recording only (tf included). Paused, it waits
      // (~start_paused: subscribers and recorders connect first, ~pause false starts it).
      if (!commands.empty()) ROS_DEBUG("replaying: %zu interactions ignored", commands.size());
      if (!paused_) replay_due();
    } else {
      for (const Command& c : commands) {
        const CommandResult r = execute(c);
        if (!r.status)
          ROS_DEBUG("interaction %s ignored: %s", command_name(c.type), r.status.message.c_str());
      }
      follow_tf();
    }
    if (!paused_) {
      outer_step();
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
  const Diagnostics d = world_->diagnostics();
  const double dt_cr = world_->critical_time_step_s();
  const double ratio = std::isfinite(dt_cr) && dt_cr > 0.0 ? world_->time_step_s() / dt_cr : 0.0;
  if (world_->instability_events() > 0) {
    stat.summaryf(diagnostic_msgs::DiagnosticStatus::ERROR, "%d instability events",
                  world_->instability_events());
  } else if (ratio > 1.0) {
    stat.summary(diagnostic_msgs::DiagnosticStatus::WARN, "time step above the critical step");
  } else if (!paused_ && params_.real_time_factor > 0.0 &&
             measured_rtf_ < 0.9 * params_.real_time_factor) {
    stat.summaryf(diagnostic_msgs::DiagnosticStatus::WARN,
                  "cannot keep up: real-time factor %.2f of %.2f", measured_rtf_,
                  params_.real_time_factor);
  } else {
    stat.summary(diagnostic_msgs::DiagnosticStatus::OK, paused_ ? "paused" : "running");
  }
  stat.add("scene", scene_path_);
  stat.add("paused", paused_);
  stat.add("integrator", integrator_name(world_->integrator()));
  // Which step runs: a fast path of central difference (grid_kernel.h, lattice_kernel.h) or the
  // general one.
  stat.add("step path", world_->step_path());
  stat.add("threads", world_->threads());
  // Fewer than "threads" while the fast path measures one thread faster (grid_kernel.h).
  stat.add("threads in use", world_->threads_in_use());
  stat.add("environment damping [1/s]", world_->environment_damping_per_s());
  stat.add("safety factor", world_->safety_factor());
  stat.add("last rejected tuning", tuning_->last_rejection());
  stat.add("simulated time [s]", d.time_s);
  stat.add("outer step rate [Hz]", outer_step_rate_hz_);
  stat.add("step rate [Hz]", step_rate_hz_);
  stat.add("real-time factor (measured)", measured_rtf_);
  stat.add("real-time factor (target)", params_.real_time_factor);
  stat.add("time step [s]", world_->time_step_s());
  stat.add("critical time step [s]", dt_cr);
  stat.add("time step / critical", ratio);
  stat.add("substeps", last_substeps_);
  stat.add("instability events", world_->instability_events());
  stat.add("recoveries", recoveries_);
  stat.add("last recovery", last_recovery_);
  stat.add("fell behind real time", lag_events_);
  stat.add("rejected feedback", interaction_->rejected_feedback());
  stat.add("states published", output_.published_states());
  stat.add("marker frames published", output_.published_marker_frames());
  stat.add("marker frames skipped (output thread busy)", output_.skipped_marker_frames());
  stat.add("live nodes", d.live_nodes);
  stat.add("live springs", d.live_springs);
  stat.add("kinetic energy [J]", d.kinetic_energy_j);
  stat.add("potential energy [J]", d.potential_energy_j());
}

}  // namespace ros_layer
}  // namespace mass_spring_sim
