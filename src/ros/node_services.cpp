// SimulationNode (node.h): the services. Each translates its request into a Session operation
// (core/session.h), which validates, applies and emits its event; nothing changes on error.
#include "node.h"

#include "conversions.h"
#include "mass_spring_sim/core/world_state.h"
#include "shutdown.h"

namespace mass_spring_sim {
namespace ros_layer {

namespace {

constexpr int kMaxStepService = 100000;

}  // namespace

// The World validates every field of a command (body, indices, list lengths, positions: finite
// and within kMaxCoordinateM) and changes nothing on error; the services only translate.
bool SimulationNode::on_pin(Pin::Request& req, Pin::Response& res) {
  const Command::Type type = req.pinned ? Command::Type::kPin : Command::Type::kUnpin;
  Command c{type, req.body, std::vector<int>(req.nodes.begin(), req.nodes.end()), {}};
  for (const auto& p : req.positions) c.positions.push_back(to_eigen(p));
  const Status st = session_->execute(c).status;
  res.success = st.ok;
  res.message = st.message;
  return true;
}

bool SimulationNode::on_grab(Grab::Request& req, Grab::Response& res) {
  const Command c{Command::Type::kGrab, req.body, {req.node}, {to_eigen(req.target)}};
  const Status st = session_->execute(c).status;
  res.success = st.ok;
  res.message = st.message;
  return true;
}

bool SimulationNode::on_release(Release::Request& req, Release::Response& res) {
  const Status st =
      session_->execute(Command{Command::Type::kRelease, req.body, {req.node}, {}}).status;
  res.success = st.ok;
  res.message = st.message;
  return true;
}

bool SimulationNode::on_cut(Cut::Request& req, Cut::Response& res) {
  const CommandResult r = session_->execute(Command{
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
  if (!world().nearest_node(to_eigen(req.point), &body, &node, &distance)) {
    res.message = "no live node";
    return true;
  }
  res.success = true;
  res.body = world().model().bodies[static_cast<std::size_t>(body)].name;
  res.node = node;
  res.distance = distance;
  return true;
}

bool SimulationNode::on_step(Step::Request& req, Step::Response& res) {
  res.success = false;
  res.steps_taken = 0;
  if (!session_->paused()) {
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
        res.message = "unstable at step " + std::to_string(k) + ": " + world().instability().reason;
        break;
      }
    }
    publish_clock();
    session_->note("step", std::to_string(res.steps_taken));
  }
  res.sim_time = world().state().time_s;
  return true;
}

bool SimulationNode::on_load_scene(LoadScene::Request& req, LoadScene::Response& res) {
  const Status st = session_->load_scene(req.path);
  if (st) ROS_INFO("%s", st.message.c_str());
  res.success = st.ok;
  res.message = st.message;
  return true;
}

bool SimulationNode::on_reset(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
  const Status st = session_->reset();
  res.success = st.ok;
  res.message = st.message;
  return true;
}

void SimulationNode::set_paused(bool paused) {
  session_->set_paused(paused);
  tuning_->refresh();
}

Status SimulationNode::switch_integrator(const std::string& name) {
  Command c;
  c.type = Command::Type::kSetIntegrator;
  c.name = name;
  const Status st = session_->execute(c).status;
  if (st) tuning_->refresh();
  return st;
}

bool SimulationNode::on_pause(std_srvs::SetBool::Request& req, std_srvs::SetBool::Response& res) {
  set_paused(req.data);
  res.success = true;
  res.message = session_->paused() ? "paused" : "running";
  return true;
}

bool SimulationNode::on_set_integrator(SetIntegrator::Request& req, SetIntegrator::Response& res) {
  const Status st = switch_integrator(req.integrator);
  res.success = st.ok;
  res.message = st ? "integrator: " + req.integrator : st.message;
  return true;
}

bool SimulationNode::on_attach(Attach::Request& req, Attach::Response& res) {
  const FrameLookup lookup = [this](const std::string& frame, Eigen::Isometry3d* pose,
                                    std::string* error) {
    return this->lookup(frame, pose, error);
  };
  const Status st = session_->attach(req.body, std::vector<int>(req.nodes.begin(), req.nodes.end()),
                                     req.frame_id, req.detach_force, lookup);
  res.success = st.ok;
  res.message = st.message;
  return true;
}

bool SimulationNode::on_detach(Detach::Request& req, Detach::Response& res) {
  const Status st =
      session_->detach(req.body, std::vector<int>(req.nodes.begin(), req.nodes.end()));
  res.success = st.ok;
  res.message = st.message;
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
  return state_access_.check_read(path, max_state_file_bytes(world().model()),
                                  "this scene's state file size", file);
}

bool SimulationNode::on_save_state(SaveState::Request& req, SaveState::Response& res) {
  const Status st = session_->save_state(req.path);
  res.success = st.ok;
  res.message = st.message;
  res.step = world().state().step;
  res.state_hash = world().state_hash();
  return true;
}

bool SimulationNode::on_load_state(LoadState::Request& req, LoadState::Response& res) {
  const Status st = session_->load_state(req.path);
  res.success = st.ok;
  res.message = st.message;
  res.step = world().state().step;
  res.state_hash = world().state_hash();
  return true;
}

}  // namespace ros_layer
}  // namespace mass_spring_sim
