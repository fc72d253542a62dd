// Commands: everything a session tells a World between steps (services, interactive-marker
// drags, tf-driven grasps and tools, live parameter changes), as data. apply() is the one place
// where they change a World. A log of (step index, command) replayed on a fresh World of the
// same scene, each command applied when the world reaches its step, reproduces the session bit
// for bit (World::state_hash), because a World is deterministic: the same state and the same
// operation give the same bits, on any thread count.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "mass_spring_sim/core/status.h"
#include "mass_spring_sim/core/unaligned.h"
#include "mass_spring_sim/core/world.h"

namespace mass_spring_sim {

struct Command {
  enum class Type {
    kPin,                 // body, nodes, positions (empty, or one per node: move the pins)
    kUnpin,               // body, nodes
    kGrab,                // body, nodes, positions (one target per node)
    kRelease,             // body, nodes
    kCut,                 // body, nodes
    kReset,               // -
    kSetIntegrator,       // name
    kObstaclePose,        // name (the obstacle), pose
    kSpringScale,         // body, values = {stiffness_scale, damping_scale}
    kEnvironmentDamping,  // values = {c [1/s]}
    kSafetyFactor,        // values = {factor}
  };
  Command() = default;
  Command(Type t, std::string b, std::vector<int> n = {}, std::vector<Eigen::Vector3d> p = {})
      : type(t), body(std::move(b)), nodes(std::move(n)), positions(std::move(p)) {}

  Type type = Type::kPin;
  std::string body;
  std::vector<int> nodes;                  // local node indices of `body`
  std::vector<Eigen::Vector3d> positions;  // [m]
  std::string name;
  Pose3d pose = Pose3d::Identity();  // unaligned: the same layout under every flag (unaligned.h)
  std::vector<double> values;
};

// "pin", "unpin", "grab", "release", "cut", "reset", "set_integrator", "obstacle_pose",
// "spring_scale", "environment_damping", "safety_factor".
const char* command_name(Command::Type type);
// Name -> type; false for a name that is no command (e.g. an outcome such as "tear").
bool parse_command(const std::string& name, Command::Type* type);

struct CommandResult {
  Status status;
  int springs_removed = 0;  // kCut
};

// Validates through the World (nothing changes on error) and applies.
CommandResult apply(World& world, const Command& command);

}  // namespace mass_spring_sim
