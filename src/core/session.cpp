// Session (session.h): the operations and the loop's step. The replay is in session_replay.cpp.
#include "mass_spring_sim/core/session.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "mass_spring_sim/core/world_state.h"

namespace mass_spring_sim {

namespace {

std::string join(const std::vector<int>& values) {
  std::string out;
  for (std::size_t k = 0; k < values.size(); ++k) out += (k ? "," : "") + std::to_string(values[k]);
  return out;
}

template <typename T>
void erase_at(std::vector<T>& v, std::size_t k) {
  v.erase(v.begin() + static_cast<std::ptrdiff_t>(k));
}

}  // namespace

Status build_world(const std::string& path, const std::string& file, const SceneLimits& limits,
                   std::unique_ptr<World>* world) {
  std::unique_ptr<World> built;
  try {
    built = std::make_unique<World>(build_model(load_scene_file(file), limits));
  } catch (const SceneError& e) {
    return Status::error(e.what());
  } catch (const std::exception& e) {
    return Status::error("scene '" + path + "': " + e.what());
  }
  if (built->model().bodies.empty()) return Status::error("scene '" + path + "': has no bodies");
  *world = std::move(built);
  return Status::success();
}

Session::Session(std::unique_ptr<World> world, std::string scene_path, SceneLimits limits,
                 SessionHooks hooks, bool paused)
    : world_(std::move(world)),
      scene_path_(std::move(scene_path)),
      limits_(limits),
      hooks_(std::move(hooks)),
      scene_fixed_dt_(!world_->time_step_auto()),
      paused_(paused) {}

// --- events -------------------------------------------------------------------------------------

SessionEvent Session::event_now(const std::string& what, const std::string& detail) const {
  SessionEvent e;
  e.what = what;
  e.detail = detail;
  e.step = world_->state().step;
  e.sim_time_s = world_->state().time_s;
  return e;
}

void Session::emit(SessionEvent event) {
  event.seq = seq_++;
  event.state_hash = world_->state_hash();
  if (hooks_.event) hooks_.event(event);
  if (replay_active_ && (event.what == "instability" || event.what == "tear"))
    replay_outcome(event);
}

void Session::changed(WorldChange change) {
  if (hooks_.world_changed) hooks_.world_changed(change);
}

Status Session::refused_during_replay() const {
  if (!replay_active_ || applying_recorded_) return Status::success();
  return Status::error(
      "replaying a recorded session (~replay): commands are refused until it ends");
}

// --- operations ---------------------------------------------------------------------------------

CommandResult Session::apply_and_emit(const Command& c, const std::string& what,
                                      const std::string& detail, bool recorded) {
  // The event carries the step and time at which the command was applied (a reset moves the
  // world back to step 0: recorded after it, a replay found itself past the reset's step).
  SessionEvent e = event_now(what.empty() ? command_name(c.type) : what, "");
  const CommandResult result = apply(*world_, c);
  if (!result.status) return result;
  if (c.type == Command::Type::kCut)
    e.detail = "springs_removed=" + std::to_string(result.springs_removed);
  if (c.type == Command::Type::kSetIntegrator) e.detail = c.name;
  if (recorded) {
    e.detail = detail;
  } else if (!detail.empty()) {
    e.detail = e.detail.empty() ? detail : e.detail + "; " + detail;
  }
  e.body = c.type == Command::Type::kObstaclePose ? c.name : c.body;
  e.nodes = c.nodes;
  e.targets = c.positions;
  e.values = c.values;
  if (c.type == Command::Type::kObstaclePose) {
    // [R | t] row by row: the exact doubles the world was given (a quaternion would round).
    e.values.clear();
    for (int r = 0; r < 3; ++r)
      for (int k = 0; k < 4; ++k) e.values.push_back(c.pose.matrix()(r, k));
  }
  emit(std::move(e));
  return result;
}

CommandResult Session::execute(const Command& command, const std::string& detail) {
  if (Status st = refused_during_replay(); !st) return CommandResult{st, 0};
  if (command.type == Command::Type::kReset) return CommandResult{reset(), 0};
  return apply_and_emit(command, "", detail);
}

Status Session::reset() {
  if (Status st = refused_during_replay(); !st) return st;
  Command reset;
  reset.type = Command::Type::kReset;
  if (Status st = apply_and_emit(reset, "", "").status; !st) return st;
  attachments_.clear();                         // reset released every grab
  scene_fixed_dt_ = !world_->time_step_auto();  // reset undoes a recovery (scene's own step)
  changed(WorldChange::kReset);
  return Status::success("reset to the scene's initial state");
}

Status Session::load_scene(const std::string& path) {
  // The path is checked by the caller's rules (hooks_.scene_file), then built within the limits.
  if (Status st = refused_during_replay(); !st) return st;
  if (path.empty()) return Status::error("path: empty");
  if (!hooks_.scene_file) return Status::error("load_scene: no scene files in this session");
  std::string file;
  std::unique_ptr<World> world;
  if (Status st = hooks_.scene_file(path, &file); !st) return st;
  if (Status st = build_world(path, file, limits_, &world); !st) return st;
  SessionEvent e = event_now("load_scene", path);  // at the step it is applied
  world_ = std::move(world);
  scene_path_ = path;
  scene_fixed_dt_ = !world_->time_step_auto();
  attachments_.clear();  // the new world has nothing grabbed
  changed(WorldChange::kScene);
  emit(std::move(e));
  return Status::success("loaded '" + path + "': " + std::to_string(world_->model().bodies.size()) +
                         " bodies, " + std::to_string(world_->model().node_count()) + " nodes");
}

Status Session::load_state(const std::string& path) {
  if (Status st = refused_during_replay(); !st) return st;
  if (!hooks_.state_file) return Status::error("load_state: no state files in this session");
  SessionEvent e = event_now("load_state", path);  // at the step it is applied
  std::string file;
  if (Status st = hooks_.state_file(path, false, &file); !st) return st;
  const Status loaded = load_state_file(*world_, file);
  if (!loaded) return loaded;
  // Like a reset: frame grasps and a drag in progress end (saved grabs stay, at their targets).
  // The loop drives dt itself unless the scene fixed it and no recovery shrank it.
  attachments_.clear();
  scene_fixed_dt_ = !world_->model().settings.time_step_auto && world_->recovery_scale() == 1.0;
  changed(WorldChange::kState);
  emit(std::move(e));
  return loaded;
}

Status Session::save_state(const std::string& path) {
  if (!hooks_.state_file) return Status::error("save_state: no state files in this session");
  std::string file;
  if (Status st = hooks_.state_file(path, true, &file); !st) return st;
  const Status st = save_state_file(*world_, file);
  if (st) emit(event_now("save_state", path));
  return st;
}

void Session::note(const std::string& what, const std::string& detail) {
  emit(event_now(what, detail));
}

void Session::set_paused(bool paused) {
  paused_ = paused;
  emit(event_now(paused_ ? "pause" : "resume", ""));
}

Status Session::attach(const std::string& body, const std::vector<int>& nodes,
                       const std::string& frame_id, double detach_force_n,
                       const FrameLookup& lookup) {
  if (Status st = refused_during_replay(); !st) return st;
  if (nodes.empty()) return Status::error("nodes: empty");
  if (!std::isfinite(detach_force_n) || detach_force_n < 0.0) {
    return Status::error("detach_force: must be >= 0 N and finite (0: never), got " +
                         std::to_string(detach_force_n));
  }
  if (frame_id.empty()) return Status::error("frame_id: empty");
  Eigen::Isometry3d pose;
  std::string error;
  if (!lookup(frame_id, &pose, &error)) return Status::error(error);
  // Every node is checked first, so that nothing changes on error. Duplicates are found in a
  // sorted copy (O(n log n): a request of 10^5 nodes must not cost 10^10 comparisons).
  std::vector<int> sorted = nodes;
  std::sort(sorted.begin(), sorted.end());
  const auto twice = std::adjacent_find(sorted.begin(), sorted.end());
  Attachment at{body, nodes, {}, frame_id, detach_force_n};
  const State& s = world_->state();
  for (int node : nodes) {
    int g = 0;
    if (Status st = world_->resolve(body, node, &g); !st) return st;
    const auto gi = static_cast<std::size_t>(g);
    if (!s.alive[gi] || s.grabbed[gi]) {
      return Status::error("node " + std::to_string(node) + " of '" + body + "' is " +
                           (s.alive[gi] ? "already grabbed" : "cut"));
    }
    if (twice != sorted.end() && *twice == node)
      return Status::error("node " + std::to_string(node) + " given twice");
    at.offsets.push_back(pose.inverse() * s.x.col(g));
  }
  // On the log as "attach" with the grab targets (a replay grabs the nodes there).
  Command c{Command::Type::kGrab, body, nodes, {}};
  for (const Eigen::Vector3d& offset : at.offsets) c.positions.push_back(pose * offset);
  if (Status st = apply_and_emit(c, "attach", frame_id).status; !st) return st;
  attachments_.push_back(std::move(at));
  return Status::success("attached " + std::to_string(nodes.size()) + " nodes to '" + frame_id +
                         "'");
}

bool Session::still_grabbed(const std::string& body, int node) const {
  int g = 0;
  return world_->resolve(body, node, &g) && world_->state().grabbed[static_cast<std::size_t>(g)];
}

Status Session::detach(const std::string& body, const std::vector<int>& nodes) {
  // The body and every index are checked like release's (an unknown body or an index outside
  // it is an error naming it, not "nothing matches"); a cut node may still be asked for.
  if (Status st = refused_during_replay(); !st) return st;
  if (world_->model().find_body(body) < 0) return Status::error("unknown body '" + body + "'");
  for (int node : nodes) {
    int g = 0;
    if (Status st = world_->resolve(body, node, &g); !st) return st;
  }
  // Membership by binary search in a sorted copy: O((a + n) log n) for a attached and n asked.
  std::vector<int> wanted = nodes;
  std::sort(wanted.begin(), wanted.end());
  std::vector<int> released;
  drop_attached([&](const Attachment& at, int node) {
    if (at.body != body) return false;
    if (!wanted.empty() && !std::binary_search(wanted.begin(), wanted.end(), node)) return false;
    // A node cut since it was attached leaves the attachment without a release.
    if (still_grabbed(body, node)) released.push_back(node);
    return true;
  });
  if (released.empty()) return Status::error("no attached node of '" + body + "' matches");
  // One release Command of the nodes released: the command a replay applies for "detach".
  const CommandResult r =
      apply_and_emit(Command{Command::Type::kRelease, body, released, {}}, "detach", "");
  if (!r.status) return r.status;
  return Status::success("detached " + std::to_string(released.size()) + " nodes");
}

// --- the loop -----------------------------------------------------------------------------------

void Session::drop_attached(const std::function<bool(const Attachment&, int)>& drop) {
  for (std::size_t a = 0; a < attachments_.size();) {
    Attachment& at = attachments_[a];
    for (std::size_t k = 0; k < at.nodes.size();) {
      if (drop(at, at.nodes[k])) {
        erase_at(at.nodes, k);
        erase_at(at.offsets, k);
      } else {
        ++k;
      }
    }
    if (at.nodes.empty()) {
      erase_at(attachments_, a);
    } else {
      ++a;
    }
  }
}

std::vector<std::string> Session::follow(const FrameLookup& lookup) {
  // Every change a frame makes is a command on the log like any other; only when the pose
  // really changed (frames move at their own rate): a still frame costs no event.
  std::vector<std::string> warnings;
  Eigen::Isometry3d pose;
  std::string error;
  const std::vector<Obstacle>& obstacles = world_->model().obstacles;
  for (std::size_t k = 0; k < obstacles.size(); ++k) {
    const Obstacle& o = obstacles[k];
    if (o.frame_id.empty()) continue;
    if (!lookup(o.frame_id, &pose, &error)) {
      warnings.push_back("obstacle '" + o.name + "' stays where it is: " + error);
      continue;
    }
    if (pose.matrix() == world_->obstacle_pose(static_cast<int>(k)).matrix()) continue;
    Command c;
    c.type = Command::Type::kObstaclePose;
    c.name = o.name;
    c.pose = pose;
    apply_and_emit(c, "", "follows '" + o.frame_id + "'");
  }
  drop_attached([this](const Attachment& at, int node) {  // a node cut since it was attached
    int g = 0;
    return !world_->resolve(at.body, node, &g) ||
           !world_->state().alive[static_cast<std::size_t>(g)];
  });
  for (std::size_t a = 0; a < attachments_.size();) {
    const Attachment& at = attachments_[a];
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
      if (moved) apply_and_emit(c, "", "follows '" + at.frame_id + "'");
    } else {
      warnings.push_back("attached nodes of '" + at.body + "' hold still: " + error);
    }
    Eigen::Vector3d force;
    if (at.detach_force_n > 0.0 &&
        world_->group_load(at.body, at.nodes, &force, nullptr, nullptr) &&
        force.norm() > at.detach_force_n) {
      // On the log as "detach" (a replay releases the nodes at this step): those still grabbed.
      Command release{Command::Type::kRelease, at.body, {}, {}};
      for (int node : at.nodes) {
        if (still_grabbed(at.body, node)) release.nodes.push_back(node);
      }
      apply_and_emit(release, "detach",
                     "detach_force exceeded: |f| = " + std::to_string(force.norm()) + " N > " +
                         std::to_string(at.detach_force_n) + " N");
      erase_at(attachments_, a);
      continue;
    }
    ++a;
  }
  return warnings;
}

int Session::substeps(double outer_step_s) const {
  if (scene_fixed_dt_) {
    const double n = std::round(outer_step_s / world_->time_step_s());
    return std::max(1, static_cast<int>(std::min(n, 1e6)));
  }
  return world_->substeps_for(outer_step_s);
}

OuterStep Session::outer_step(double outer_step_s, const std::function<bool()>& stop) {
  OuterStep out;
  out.substeps = substeps(outer_step_s);
  const int n = out.substeps;
  if (!scene_fixed_dt_) {
    // n steps of outer/n each: simulated time advances by exactly the outer step, and the step
    // stays below safety_factor * dt_cr (the core picks n). set_time_step restarts the scheme
    // (Eq. 6) only when dt actually changes (after a pin, cut or reset).
    const double dt = outer_step_s / n;
    if (std::abs(world_->time_step_s() - dt) > 1e-12 * dt) {
      std::string warning;
      if (Status st = world_->set_time_step(dt, &warning); !st)
        out.error = "set_time_step(" + std::to_string(dt) + "): " + st.message;
    }
  }
  const double t0 = world_->state().time_s;
  // In pieces up to the next blow-up check (at most one batch of the world: World::step_n).
  while (out.steps_taken < n && !(stop && stop())) {
    const int piece = std::min(n - out.steps_taken, world_->steps_to_check());
    const int done = world_->step_n(piece);
    out.steps_taken += done;
    if (done < piece) {
      out.unstable = true;
      break;
    }
  }
  const double advanced = world_->state().time_s - t0;
  if (advanced > 0.0 && std::isfinite(advanced)) out.advanced_s = advanced;
  report_tears();
  if (out.unstable) recover();
  return out;
}

void Session::recover() {
  const std::string reason = world_->instability().reason;
  last_recovery_ = world_->recover();
  ++recoveries_;
  // recover() made the world's step automatic (and smaller): the loop follows it from now on,
  // n substeps of outer_step / n each, below the recovered automatic step.
  scene_fixed_dt_ = false;
  emit(event_now("instability", reason + "; " + last_recovery_));
}

void Session::report_tears() {
  const std::vector<int> torn = world_->take_torn_springs();
  if (torn.empty()) return;
  // Model spring indices; the markers drop them at the next build (active springs only).
  emit(event_now("tear", "springs=" + join(torn)));
}

}  // namespace mass_spring_sim
