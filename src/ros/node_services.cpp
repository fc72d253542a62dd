// SimulationNode (node.h): the services. Each validates (the World's Status), applies and
// answers; nothing changes on error.
#include "mass_spring_sim/ros/node.h"

#include <algorithm>
#include <filesystem>
#include <sstream>

#include "mass_spring_sim/core/state_file.h"
#include "mass_spring_sim/ros/conversions.h"
#include "mass_spring_sim/ros/shutdown.h"

namespace mass_spring_sim {
namespace ros_layer {

namespace {

constexpr int kMaxStepService = 100000;

}  // namespace

// --- services: validate (the World's Status), apply, answer; nothing changes on error --------

// The World validates every field of a command (body, indices, list lengths, positions: finite
// and within kMaxCoordinateM) and changes nothing on error; the services only translate.
bool SimulationNode::on_pin(Pin::Request& req, Pin::Response& res) {
  Command c{req.pinned ? Command::Type::kPin : Command::Type::kUnpin, req.body,
            std::vector<int>(req.nodes.begin(), req.nodes.end()), {}};
  for (const auto& p : req.positions) c.positions.push_back(to_eigen(p));
  const Status st = execute(c).status;  // the World checks positions (finite, within 1e9 m)
  res.success = st.ok;
  res.message = st.message;
  return true;
}

bool SimulationNode::on_grab(Grab::Request& req, Grab::Response& res) {
  const Status st =
      execute(Command{Command::Type::kGrab, req.body, {req.node}, {to_eigen(req.target)}}).status;
  res.success = st.ok;
  res.message = st.message;
  return true;
}

bool SimulationNode::on_release(Release::Request& req, Release::Response& res) {
  const Status st = execute(Command{Command::Type::kRelease, req.body, {req.node}, {}}).status;
  res.success = st.ok;
  res.message = st.message;
  return true;
}

bool SimulationNode::on_cut(Cut::Request& req, Cut::Response& res) {
  const CommandResult r = execute(Command{
      Command::Type::kCut, req.body, std::vector<int>(req.nodes.begin(), req.nodes.end()), {}});
  res.success = r.status.ok;
  res.message = r.status.message;
  res.springs_removed = r.status ? r.springs_removed : 0;
  return true;
}

bool SimulationNode::on_nearest_node(NearestNode::Request& req, NearestNode::Response& res) {
  res.success = false;
  if (Status st = check_position(to_eigen(req.point), "point"); !st) {
    res.message = st.message;
    return true;
  }
  int body = -1, node = -1;
  double distance = 0.0;
  if (!world_->nearest_node(to_eigen(req.point), &body, &node, &distance)) {
    res.message = "no live node";
    return true;
  }
  res.success = true;
  res.body = world_->model().bodies[static_cast<std::size_t>(body)].name;
  res.node = node;
  res.distance = distance;
  return true;
}

bool SimulationNode::on_step(Step::Request& req, Step::Response& res) {
  res.success = false;
  res.steps_taken = 0;
  if (!paused_) {
    res.message = "~step works while paused: call ~pause with data: true first";
  } else if (req.steps < 1 || req.steps > kMaxStepService) {
    res.message = "steps: must be in [1, " + std::to_string(kMaxStepService) + "], got " +
                  std::to_string(req.steps);
  } else {
    res.success = true;
    for (int k = 0; k < req.steps && !shutdown_requested(); ++k) {
      ++res.steps_taken;
      if (!outer_step()) {
        res.success = false;
        res.message = "unstable at step " + std::to_string(k) + ": " + world_->instability().reason;
        break;
      }
    }
    publish_clock();
    publish_event(make_event(*world_, "step", std::to_string(res.steps_taken)));
  }
  res.sim_time = world_->state().time_s;
  return true;
}

Status SimulationNode::load_scene(const std::string& path) {
  // Untrusted path: resolved (package://), checked against ~scene_dirs and ~max_scene_bytes,
  // then only the canonical file is opened; the scene is built within ~max_nodes/~max_springs.
  std::unique_ptr<World> world;
  std::string file;
  Status st = path.empty() ? Status::error("path: empty") : Status::success();
  if (st && (file = resolve_path(path)).empty())
    st = Status::error("path: '" + path + "': unknown package");
  if (st) {
    st = scene_access_.check_read(file, static_cast<std::uintmax_t>(params_.max_scene_bytes),
                                  "~max_scene_bytes", &file);
  }
  if (st) st = load_world(path, file, &world);
  if (!st) return st;
  Event e = make_event(*world_, "load_scene", path);  // at the step it is applied
  swap_in(std::move(world), path);
  publish_event(e);
  std::ostringstream msg;
  msg << "loaded '" << path << "': " << world_->model().bodies.size() << " bodies, "
      << world_->model().node_count() << " nodes";
  ROS_INFO("%s", msg.str().c_str());
  return Status::success(msg.str());
}

bool SimulationNode::on_load_scene(LoadScene::Request& req, LoadScene::Response& res) {
  const Status st = load_scene(req.path);
  res.success = st.ok;
  res.message = st.message;
  return true;
}

Status SimulationNode::reset_world() {
  // The world's reset is a Command like every other change (on ~events as "reset"); what the
  // node holds beside the world follows it.
  Command reset;
  reset.type = Command::Type::kReset;
  const Status st = execute(reset).status;
  if (!st) return st;
  attachments_.clear();  // reset released every grab
  scene_fixed_dt_ = !world_->time_step_auto();  // reset undoes a recovery (scene's own step)
  interaction_->set_world(*world_, *markers_, frame_id_);  // drops a drag in progress
  return Status::success("reset to the scene's initial state");
}

bool SimulationNode::on_reset(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
  const Status st = reset_world();
  res.success = st.ok;
  res.message = st.message;
  return true;
}

void SimulationNode::set_paused(bool paused) {
  paused_ = paused;
  publish_event(make_event(*world_, paused_ ? "pause" : "resume", ""));
  tuning_->refresh();
}

Status SimulationNode::switch_integrator(const std::string& name) {
  Command c;
  c.type = Command::Type::kSetIntegrator;
  c.name = name;
  const Status st = execute(c).status;
  if (st) tuning_->refresh();
  return st;
}

Status SimulationNode::execute_tuning(const Command& command) {
  std::string why;
  if (refuse_during_replay(&why)) return Status::error(why);
  return execute(command).status;
}

bool SimulationNode::on_pause(std_srvs::SetBool::Request& req, std_srvs::SetBool::Response& res) {
  set_paused(req.data);
  res.success = true;
  res.message = paused_ ? "paused" : "running";
  return true;
}

bool SimulationNode::on_set_integrator(SetIntegrator::Request& req,
                                       SetIntegrator::Response& res) {
  const Status st = switch_integrator(req.integrator);
  res.success = st.ok;
  res.message = st ? "integrator: " + req.integrator : st.message;
  return true;
}

bool SimulationNode::on_attach(Attach::Request& req, Attach::Response& res) {
  res.success = false;
  Attachment at;
  at.body = req.body;
  at.nodes.assign(req.nodes.begin(), req.nodes.end());
  at.frame_id = req.frame_id;
  at.detach_force_n = req.detach_force;
  Eigen::Isometry3d pose;
  std::string error;
  if (at.nodes.empty()) {
    res.message = "nodes: empty";
  } else if (!std::isfinite(req.detach_force) || req.detach_force < 0.0) {
    res.message = "detach_force: must be >= 0 N and finite (0: never), got " +
                  std::to_string(req.detach_force);
  } else if (req.frame_id.empty()) {
    res.message = "frame_id: empty";
  } else if (!lookup(req.frame_id, &pose, &error)) {
    res.message = error;
  } else {
    // Validate every node first, so that nothing changes on error. Duplicates are found in a
    // sorted copy (O(n log n): a request of 10^5 nodes must not cost 10^10 comparisons).
    std::vector<int> sorted = at.nodes;
    std::sort(sorted.begin(), sorted.end());
    const auto twice = std::adjacent_find(sorted.begin(), sorted.end());
    for (int node : at.nodes) {
      int g = 0;
      if (Status st = world_->resolve(at.body, node, &g); !st) {
        res.message = st.message;
        return true;
      }
      const auto gi = static_cast<std::size_t>(g);
      if (!world_->state().alive[gi] || world_->state().grabbed[gi]) {
        res.message = "node " + std::to_string(node) + " of '" + at.body + "' is " +
                      (world_->state().alive[gi] ? "already grabbed" : "cut");
        return true;
      }
      if (twice != sorted.end() && *twice == node) {
        res.message = "node " + std::to_string(node) + " given twice";
        return true;
      }
      at.offsets.push_back(pose.inverse() * world_->state().x.col(g));
    }
    // On ~events as "attach" with the grab targets (a replay grabs the nodes there).
    Command c{Command::Type::kGrab, at.body, at.nodes, {}};
    for (std::size_t k = 0; k < at.nodes.size(); ++k) c.positions.push_back(pose * at.offsets[k]);
    const CommandResult r = apply(*world_, c);
    if (!r.status) {
      res.message = r.status.message;
      return true;
    }
    Event e = make_event(*world_, c, r);
    e.what = "attach";
    e.detail = req.frame_id;
    publish_event(e);
    attachments_.push_back(std::move(at));
    res.success = true;
    res.message =
        "attached " + std::to_string(req.nodes.size()) + " nodes to '" + req.frame_id + "'";
  }
  return true;
}

bool SimulationNode::still_grabbed(const std::string& body, int node) const {
  int g = 0;
  return world_->resolve(body, node, &g) && world_->state().grabbed[static_cast<std::size_t>(g)];
}

std::vector<int> SimulationNode::detach(const std::string& body, const std::vector<int>& nodes) {
  // Membership by binary search in a sorted copy: O((a + n) log n) for a attached and n asked.
  std::vector<int> wanted = nodes;
  std::sort(wanted.begin(), wanted.end());
  std::vector<int> released;
  for (std::size_t a = 0; a < attachments_.size();) {
    Attachment& at = attachments_[a];
    if (at.body == body) {
      for (std::size_t k = 0; k < at.nodes.size();) {
        if (wanted.empty() || std::binary_search(wanted.begin(), wanted.end(), at.nodes[k])) {
          // A node cut since it was attached (the loop has not yet dropped it from the
          // attachment) leaves it without a release.
          if (still_grabbed(body, at.nodes[k])) released.push_back(at.nodes[k]);
          at.nodes.erase(at.nodes.begin() + static_cast<std::ptrdiff_t>(k));
          at.offsets.erase(at.offsets.begin() + static_cast<std::ptrdiff_t>(k));
        } else {
          ++k;
        }
      }
    }
    if (at.nodes.empty()) {
      attachments_.erase(attachments_.begin() + static_cast<std::ptrdiff_t>(a));
    } else {
      ++a;
    }
  }
  // The world changes by one release Command of the released nodes: the command a replay
  // applies for the "detach" event (one release per node, as before, was another path).
  if (!released.empty()) apply(*world_, Command{Command::Type::kRelease, body, released, {}});
  return released;
}

bool SimulationNode::on_detach(Detach::Request& req, Detach::Response& res) {
  // The body and every index are checked like ~release's (an unknown body or an index outside
  // it is an error naming it, not "nothing matches"); a cut node may still be asked for.
  res.success = false;
  if (world_->model().find_body(req.body) < 0) {
    res.message = "unknown body '" + req.body + "'";
    return true;
  }
  for (int node : req.nodes) {
    int g = 0;
    if (Status st = world_->resolve(req.body, node, &g); !st) {
      res.message = st.message;
      return true;
    }
  }
  const std::vector<int> nodes(req.nodes.begin(), req.nodes.end());
  const std::vector<int> released = detach(req.body, nodes);
  res.success = !released.empty();
  if (res.success) {
    // The nodes actually released (a replay releases them at this step).
    Event e = make_event(*world_, "detach", "");
    e.body = req.body;
    e.nodes = released;
    publish_event(e);
    res.message = "detached " + std::to_string(released.size()) + " nodes";
  } else {
    res.message = "no attached node of '" + req.body + "' matches";
  }
  return true;
}

Status SimulationNode::init_state_access() {
  // ~state_dir, or the ROS home: the one directory state files are read from and written to.
  if (!params_.state_dir.empty()) {
    state_dir_ = resolve_path(params_.state_dir);
    return state_access_.add(state_dir_, "~state_dir");
  }
  const char* ros_home = std::getenv("ROS_HOME");
  const char* home = std::getenv("HOME");
  state_dir_ = ros_home && *ros_home ? ros_home : home && *home ? std::string(home) + "/.ros" : "";
  if (Status st = state_access_.add(state_dir_, "~state_dir (default)"); !st)
    ROS_WARN("%s; ~save_state and ~load_state refuse every path", st.message.c_str());
  return Status::success();
}

Status SimulationNode::state_path(const std::string& request, bool write, std::string* file) const {
  // A relative name is taken inside ~state_dir; the result is checked like any path from a
  // request (file_access.h: canonical, inside the directory, a regular file).
  std::string path = request;
  if (!request.empty() && request.front() != '/' && !state_dir_.empty())
    path = state_dir_ + "/" + request;
  if (write) return state_access_.check_write(path, file);
  return state_access_.check_read(path, max_state_file_bytes(world_->model()),
                                  "this scene's state file size", file);
}

bool SimulationNode::on_save_state(SaveState::Request& req, SaveState::Response& res) {
  std::string file;
  Status st = state_path(req.path, true, &file);
  if (st) st = save_state_file(*world_, file);
  if (st) publish_event(make_event(*world_, "save_state", req.path));
  res.success = st.ok;
  res.message = st.message;
  res.step = world_->state().step;
  res.state_hash = world_->state_hash();
  return true;
}

Status SimulationNode::load_state(const std::string& path) {
  Event e = make_event(*world_, "load_state", path);  // at the step it is applied
  std::string file;
  Status st = state_path(path, false, &file);
  if (st) st = load_state_file(*world_, file);
  if (!st) return st;
  // Like a reset: tf grasps and a drag in progress end (saved grabs stay, at their targets).
  // The loop drives dt itself unless the scene fixed it and no recovery shrank it.
  attachments_.clear();
  scene_fixed_dt_ = !world_->model().settings.time_step_auto && world_->recovery_scale() == 1.0;
  interaction_->set_world(*world_, *markers_, frame_id_);
  scene_changed_ = true;
  publish_event(e);
  return st;
}

bool SimulationNode::on_load_state(LoadState::Request& req, LoadState::Response& res) {
  const Status st = load_state(req.path);
  res.success = st.ok;
  res.message = st.message;
  res.step = world_->state().step;
  res.state_hash = world_->state_hash();
  return true;
}

}  // namespace ros_layer
}  // namespace mass_spring_sim
