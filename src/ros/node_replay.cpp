// SimulationNode (node.h): the replay of a recorded bag (~replay). Recorded commands are applied
// at their steps through the same paths as live ones, each checked against its recorded hash.
#include "mass_spring_sim/ros/node.h"

#include <rosbag/bag.h>
#include <rosbag/view.h>

#include <sstream>

namespace mass_spring_sim {
namespace ros_layer {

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

// --- replay -----------------------------------------------------------------------------------

Status SimulationNode::open_replay(const std::string& path) {
  try {
    rosbag::Bag bag(path, rosbag::bagmode::Read);
    rosbag::View view(bag, rosbag::TypeQuery("mass_spring_sim/Event"));
    for (const rosbag::MessageInstance& m : view) {
      const Event::ConstPtr e = m.instantiate<Event>();
      if (e) replay_events_.push_back(*e);
    }
  } catch (const rosbag::BagException& e) {
    return Status::error("~replay: '" + path + "': " + e.what());
  }
  if (replay_events_.empty())
    return Status::error("~replay: '" + path + "': no mass_spring_sim/Event messages in the bag");
  // A gap in header.seq is a lost event: the replay could not be exact.
  for (std::size_t k = 1; k < replay_events_.size(); ++k) {
    if (replay_events_[k].header.seq != replay_events_[k - 1].header.seq + 1) {
      return Status::error("~replay: '" + path + "': events missing in the bag (seq " +
                           std::to_string(replay_events_[k - 1].header.seq) + " is followed by " +
                           std::to_string(replay_events_[k].header.seq) + ")");
    }
  }
  replay_active_ = true;
  ROS_INFO("mass_spring_node: replaying %zu events of '%s' (steps %ld to %ld)",
           replay_events_.size(), path.c_str(), static_cast<long>(replay_events_.front().step),
           static_cast<long>(replay_events_.back().step));
  return Status::success();
}

bool SimulationNode::refuse_during_replay(std::string* message) const {
  if (!replay_active_ || applying_recorded_) return false;
  *message = "replaying a recorded session (~replay): commands are refused until it ends";
  return true;
}

void SimulationNode::replay_due() {
  while (replay_active_ && replay_next_ < replay_events_.size()) {
    const Event& e = replay_events_[replay_next_];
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
                        " (the same ~outer_step as the recording?)");
    }
    ++replay_next_;
    Status st;
    applying_recorded_ = true;
    // The node's own operations, as the services run them (no made-up requests).
    if (kind == EventKind::kCommand && c.type == Command::Type::kReset) {
      st = reset_world();
    } else if (kind == EventKind::kCommand) {
      st = execute(c, e.detail).status;
    } else if (kind == EventKind::kNodeLevel && e.what == "load_scene") {
      st = load_scene(e.detail);
    } else if (kind == EventKind::kNodeLevel) {
      st = load_state(e.detail);
    }
    applying_recorded_ = false;
    if (!st) return end_replay("diverged: " + which + " at step " + std::to_string(e.step) +
                               " was refused: " + st.message);
    if (world_->state_hash() != e.state_hash) {
      return end_replay("diverged: after " + which + " at step " + std::to_string(e.step) +
                        " the state hash is " + hex(world_->state_hash()) + ", recorded " +
                        hex(e.state_hash));
    }
    ++replay_applied_;
  }
  if (replay_active_) end_replay("done");
}

void SimulationNode::replay_outcome(const Event& produced) {
  const std::string which = "'" + produced.what + "' at step " + std::to_string(produced.step);
  if (replay_next_ >= replay_events_.size())
    return end_replay("diverged: the replay produced " + which +
                      ", the recording has no more events");
  const Event& e = replay_events_[replay_next_];
  if (e.what != produced.what || e.step != produced.step || e.detail != produced.detail ||
      e.state_hash != produced.state_hash) {
    return end_replay("diverged: the replay produced " + which + " (" + produced.detail +
                      "), the recording's next event is '" + e.what + "' at step " +
                      std::to_string(e.step) + " (" + e.detail + ")");
  }
  ++replay_next_;
  ++replay_applied_;
}

void SimulationNode::end_replay(const std::string& how) {
  replay_active_ = false;
  paused_ = true;
  std::ostringstream m;
  m << "replay " << how << ": " << replay_applied_ << " of " << replay_events_.size()
    << " events, step " << world_->state().step << ", state hash " << hex(world_->state_hash())
    << "; paused, commands are taken again";
  if (how == "done") {
    ROS_INFO("%s", m.str().c_str());
  } else {
    ROS_ERROR("%s", m.str().c_str());
  }
  publish_event(make_event(*world_, "replay", m.str()));
}

}  // namespace ros_layer
}  // namespace mass_spring_sim
