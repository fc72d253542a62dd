// Commands: everything the simulation is told, by services or by interactive-marker feedback.
// A command is data; apply() is the one place where the ROS layer changes a World, and it is
// only called between steps (see SimulationNode for the threading assumption). Every applied
// command is published on ~events, which makes a session replayable.
#pragma once

#include <Eigen/Core>

#include <string>
#include <vector>

#include "mass_spring_sim/Event.h"
#include "mass_spring_sim/core/status.h"
#include "mass_spring_sim/core/world.h"

namespace mass_spring_sim {
namespace ros_layer {

struct Command {
  enum class Type { kPin, kUnpin, kGrab, kRelease, kCut };
  Type type = Type::kPin;
  std::string body;
  std::vector<int> nodes;                  // local node indices
  std::vector<Eigen::Vector3d> positions;  // pin positions (empty or one per node) / grab target
};

const char* command_name(Command::Type type);

struct CommandResult {
  Status status;
  int springs_removed = 0;
};

// Validates through the World (nothing changes on error) and applies.
CommandResult apply(World& world, const Command& command);

// The ~events message of an applied command.
Event make_event(const World& world, const Command& command, const CommandResult& result);
// The ~events message of a node-level action (reset, pause, resume, step, load_scene).
Event make_event(const World& world, const std::string& what, const std::string& detail);

}  // namespace ros_layer
}  // namespace mass_spring_sim
