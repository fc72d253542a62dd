#include "mass_spring_sim/ros/commands.h"

#include "mass_spring_sim/ros/conversions.h"

namespace mass_spring_sim {
namespace ros_layer {

const char* command_name(Command::Type type) {
  switch (type) {
    case Command::Type::kPin:
      return "pin";
    case Command::Type::kUnpin:
      return "unpin";
    case Command::Type::kGrab:
      return "grab";
    case Command::Type::kRelease:
      return "release";
    case Command::Type::kCut:
      return "cut";
  }
  return "unknown";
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
      if (c.nodes.size() != 1 || c.positions.size() != 1)
        r.status = Status::error("grab: needs exactly one node and one target");
      else
        r.status = world.grab(c.body, c.nodes[0], c.positions[0]);
      break;
    case Command::Type::kRelease:
      if (c.nodes.size() != 1)
        r.status = Status::error("release: needs exactly one node");
      else
        r.status = world.release(c.body, c.nodes[0]);
      break;
    case Command::Type::kCut:
      r.status = world.cut(c.body, c.nodes, &r.springs_removed);
      break;
  }
  return r;
}

Event make_event(const World& world, const std::string& what, const std::string& detail) {
  Event e;
  e.what = what;
  e.detail = detail;
  e.step = world.state().step;
  e.sim_time = world.state().time_s;
  return e;
}

Event make_event(const World& world, const Command& c, const CommandResult& result) {
  Event e = make_event(world, command_name(c.type),
                       c.type == Command::Type::kCut
                           ? "springs_removed=" + std::to_string(result.springs_removed)
                           : std::string());
  e.body = c.body;
  e.nodes = c.nodes;
  for (const Eigen::Vector3d& p : c.positions) e.targets.push_back(to_point(p));
  return e;
}

}  // namespace ros_layer
}  // namespace mass_spring_sim
