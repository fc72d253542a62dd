// Session (session.h): the replay of recorded events. Each is applied at its step through the
// same operation as live, and checked against its recorded state hash.
#include <sstream>

#include "mass_spring_sim/core/session.h"

namespace mass_spring_sim {

namespace {

// A replay waits for a recorded instability until the world is this many steps past the step it
// was recorded at (the step it was rolled back to): a roll-back goes back a few blow-up checks
// (32 steps each) and one outer step, far fewer.
constexpr std::int64_t kInstabilityWindowSteps = 4096;

std::string hex(std::uint64_t v) {
  std::ostringstream s;
  s << std::hex << v;
  return s.str();
}

}  // namespace

EventKind classify(const SessionEvent& e, Command* c, std::string* error) {
  if (e.what == "instability" || e.what == "tear") return EventKind::kOutcome;
  if (e.what == "load_scene" || e.what == "load_state") return EventKind::kScene;
  std::string what = e.what;
  if (what == "attach") what = "grab";  // attach grabs the nodes at their recorded targets
  if (what == "detach") what = "release";
  Command::Type type;
  if (!parse_command(what, &type)) return EventKind::kNone;
  *c = Command(type, e.body, e.nodes, e.targets);
  c->values = e.values;
  if (type == Command::Type::kSetIntegrator) c->name = e.detail;
  if (type == Command::Type::kObstaclePose) {
    if (e.values.size() != 12) {
      *error = "obstacle_pose event without its 12 values [R | t]";
      return EventKind::kNone;
    }
    c->name = e.body;
    c->values.clear();
    for (int r = 0; r < 3; ++r)
      for (int k = 0; k < 4; ++k)
        c->pose.matrix()(r, k) = e.values[static_cast<std::size_t>(4 * r + k)];
  }
  return EventKind::kCommand;
}

Status Session::start_replay(std::vector<SessionEvent> events, const std::string& name) {
  if (events.empty()) return Status::error("~replay: '" + name + "': no events to replay");
  // A gap in seq is a lost event: the replay could not be exact.
  for (std::size_t k = 1; k < events.size(); ++k) {
    if (events[k].seq != events[k - 1].seq + 1) {
      return Status::error("~replay: '" + name + "': events missing (seq " +
                           std::to_string(events[k - 1].seq) + " is followed by " +
                           std::to_string(events[k].seq) + ")");
    }
  }
  replay_events_ = std::move(events);
  replay_name_ = name;
  replay_next_ = replay_applied_ = 0;
  replay_active_ = true;
  return Status::success("replaying " + std::to_string(replay_events_.size()) + " events of '" +
                         name + "' (steps " + std::to_string(replay_events_.front().step) + " to " +
                         std::to_string(replay_events_.back().step) + ")");
}

Status Session::replay_event(EventKind kind, const Command& c, const SessionEvent& e) {
  // The session's own operations, as live requests run them; a command is emitted again as it
  // was recorded (an attach as "attach", with its detail), so a replay's events replay too.
  applying_recorded_ = true;
  Status st;
  if (kind == EventKind::kCommand && c.type == Command::Type::kReset) {
    st = reset();
  } else if (kind == EventKind::kCommand) {
    st = apply_and_emit(c, e.what, e.detail, true).status;
  } else if (kind == EventKind::kScene && e.what == "load_scene") {
    st = load_scene(e.detail);
  } else if (kind == EventKind::kScene) {
    st = load_state(e.detail);
  }
  applying_recorded_ = false;
  return st;
}

void Session::replay_due() {
  while (replay_active_ && replay_next_ < replay_events_.size()) {
    const SessionEvent& e = replay_events_[replay_next_];
    const std::string which = "event " + std::to_string(replay_next_) + " '" + e.what + "'";
    const std::int64_t step = world_->state().step;
    Command c;
    std::string error;
    const EventKind kind = classify(e, &c, &error);
    if (!error.empty()) return end_replay("diverged: " + which + ": " + error);
    if (kind == EventKind::kOutcome) {
      // Waits for the replay's own (replay_outcome); a tear is reported at the step it happened.
      const std::int64_t window = e.what == "tear" ? 0 : kInstabilityWindowSteps;
      if (step > e.step + window) {
        return end_replay("diverged: " + which + " at step " + std::to_string(e.step) +
                          " did not happen in the replay (now at step " + std::to_string(step) +
                          ")");
      }
      return;
    }
    if (step < e.step) return;  // not yet: the loop steps on
    if (step > e.step) {
      return end_replay("diverged: " + which + " was recorded at step " + std::to_string(e.step) +
                        ", the replay is already at step " + std::to_string(step) +
                        " (the same outer step as the recording?)");
    }
    ++replay_next_;
    if (Status st = replay_event(kind, c, e); !st) {
      return end_replay("diverged: " + which + " at step " + std::to_string(e.step) +
                        " was refused: " + st.message);
    }
    if (world_->state_hash() != e.state_hash) {
      return end_replay("diverged: after " + which + " at step " + std::to_string(e.step) +
                        " the state hash is " + hex(world_->state_hash()) + ", recorded " +
                        hex(e.state_hash));
    }
    ++replay_applied_;
  }
  if (replay_active_) end_replay("done");
}

void Session::replay_outcome(const SessionEvent& produced) {
  const std::string which = "'" + produced.what + "' at step " + std::to_string(produced.step);
  if (replay_next_ >= replay_events_.size())
    return end_replay("diverged: the replay produced " + which +
                      ", the recording has no more events");
  const SessionEvent& e = replay_events_[replay_next_];
  if (e.what != produced.what || e.step != produced.step || e.detail != produced.detail ||
      e.state_hash != produced.state_hash) {
    return end_replay("diverged: the replay produced " + which + " (" + produced.detail +
                      "), the recording's next event is '" + e.what + "' at step " +
                      std::to_string(e.step) + " (" + e.detail + ")");
  }
  ++replay_next_;
  ++replay_applied_;
}

void Session::end_replay(const std::string& how) {
  replay_active_ = false;
  paused_ = true;
  std::ostringstream m;
  m << "replay " << how << ": " << replay_applied_ << " of " << replay_events_.size()
    << " events, step " << world_->state().step << ", state hash " << hex(world_->state_hash())
    << "; paused, commands are taken again";
  emit(event_now("replay", m.str()));
}

}  // namespace mass_spring_sim
