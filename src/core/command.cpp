#include "mass_spring_sim/core/session.h"

namespace mass_spring_sim {

namespace {

struct CommandName {
  Command::Type type;
  const char* name;
};

constexpr CommandName kCommandNames[] = {
    {Command::Type::kPin, "pin"},
    {Command::Type::kUnpin, "unpin"},
    {Command::Type::kGrab, "grab"},
    {Command::Type::kRelease, "release"},
    {Command::Type::kCut, "cut"},
    {Command::Type::kReset, "reset"},
    {Command::Type::kSetIntegrator, "set_integrator"},
    {Command::Type::kObstaclePose, "obstacle_pose"},
    {Command::Type::kSpringScale, "spring_scale"},
    {Command::Type::kEnvironmentDamping, "environment_damping"},
    {Command::Type::kSafetyFactor, "safety_factor"},
};

Status values_count(const Command& c, std::size_t n) {
  if (c.values.size() == n) return Status::success();
  return Status::error(std::string(command_name(c.type)) + ": values: " + std::to_string(n) +
                       " expected, got " + std::to_string(c.values.size()));
}

}  // namespace

const char* command_name(Command::Type type) {
  for (const CommandName& n : kCommandNames)
    if (n.type == type) return n.name;
  return "unknown";
}

bool parse_command(const std::string& name, Command::Type* type) {
  for (const CommandName& n : kCommandNames) {
    if (name == n.name) {
      *type = n.type;
      return true;
    }
  }
  return false;
}

CommandResult apply(World& world, const Command& c) {
  CommandResult r;
  switch (c.type) {
    case Command::Type::kPin:
      r.status = world.pin(c.body, c.nodes, true, c.positions);
      break;
    case Command::Type::kUnpin:
      r.status = world.pin(c.body, c.nodes, false, c.positions);
      break;
    case Command::Type::kGrab:
      r.status = world.grab(c.body, c.nodes, c.positions);
      break;
    case Command::Type::kRelease:
      r.status = world.release(c.body, c.nodes);
      break;
    case Command::Type::kCut:
      r.status = world.cut(c.body, c.nodes, &r.springs_removed);
      break;
    case Command::Type::kReset:
      world.reset();
      break;
    case Command::Type::kSetIntegrator:
      r.status = world.set_integrator(c.name);
      break;
    case Command::Type::kObstaclePose:
      r.status = world.set_obstacle_pose(c.name, c.pose);
      break;
    case Command::Type::kSpringScale:
      r.status = values_count(c, 2);
      if (r.status) r.status = world.set_spring_scale(c.body, c.values[0], c.values[1]);
      break;
    case Command::Type::kEnvironmentDamping:
      r.status = values_count(c, 1);
      if (r.status) r.status = world.set_environment_damping(c.values[0]);
      break;
    case Command::Type::kSafetyFactor:
      r.status = values_count(c, 1);
      if (r.status) r.status = world.set_safety_factor(c.values[0]);
      break;
  }
  return r;
}

}  // namespace mass_spring_sim
