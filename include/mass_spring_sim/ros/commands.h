// Commands (core/command.h) on ~events: what the node applied, as Event messages, and back.
// apply() (core) is the one place where the ROS layer changes a World, and it is only called
// between steps (see SimulationNode for the threading assumption). Every applied command is
// published on ~events with its step index and the state hash after it, which makes a session
// replayable (~replay).
#pragma once

#include <string>

#include "mass_spring_sim/Event.h"
#include "mass_spring_sim/core/command.h"
#include "mass_spring_sim/core/world.h"

namespace mass_spring_sim {
namespace ros_layer {

// The ~events message of an applied command.
Event make_event(const World& world, const Command& command, const CommandResult& result);
// The ~events message of anything else (reset, pause, resume, step, load_scene, tear, ...).
Event make_event(const World& world, const std::string& what, const std::string& detail);

// What a recorded event asks a replay to do.
enum class EventKind {
  kCommand,    // a Command (`command` is set)
  kNodeLevel,  // load_scene / load_state (the node applies them: path in detail)
  kOutcome,    // instability, tear: the replay must produce it itself
  kNone,       // pause, resume, step, save_state, replay: nothing to apply
};
// Classifies `e` and, for a command, rebuilds it exactly (attach -> grab, detach -> release).
// A malformed command event (e.g. obstacle_pose without 12 values) gives kNone and an error.
EventKind classify(const Event& e, Command* command, std::string* error);

}  // namespace ros_layer
}  // namespace mass_spring_sim
