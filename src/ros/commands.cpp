#include "mass_spring_sim/ros/commands.h"

#include "mass_spring_sim/ros/conversions.h"

namespace mass_spring_sim {
namespace ros_layer {

Event make_event(const World& world, const std::string& what, const std::string& detail) {
  Event e;
  e.what = what;
  e.detail = detail;
  e.step = world.state().step;
  e.sim_time = world.state().time_s;
  return e;
}

Event make_event(const World& world, const Command& c, const CommandResult& result) {
  std::string detail;
  if (c.type == Command::Type::kCut)
    detail = "springs_removed=" + std::to_string(result.springs_removed);
  if (c.type == Command::Type::kSetIntegrator) detail = c.name;
  Event e = make_event(world, command_name(c.type), detail);
  e.body = c.type == Command::Type::kObstaclePose ? c.name : c.body;
  e.nodes = c.nodes;
  for (const Eigen::Vector3d& p : c.positions) e.targets.push_back(to_point(p));
  e.values = c.values;
  if (c.type == Command::Type::kObstaclePose) {
    // [R | t] row by row: the exact doubles the world was given (a quaternion would round).
    e.values.clear();
    for (int r = 0; r < 3; ++r)
      for (int k = 0; k < 4; ++k) e.values.push_back(c.pose.matrix()(r, k));
  }
  return e;
}

EventKind classify(const Event& e, Command* c, std::string* error) {
  if (e.what == "instability" || e.what == "tear") return EventKind::kOutcome;
  if (e.what == "load_scene" || e.what == "load_state") return EventKind::kNodeLevel;
  Command::Type type;
  std::string what = e.what;
  if (what == "attach") what = "grab";  // attach grabs the nodes at their recorded targets
  if (what == "detach") what = "release";
  if (!parse_command(what, &type)) return EventKind::kNone;
  *c = Command();
  c->type = type;
  c->body = e.body;
  c->nodes.assign(e.nodes.begin(), e.nodes.end());
  for (const auto& p : e.targets) c->positions.push_back(to_eigen(p));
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

}  // namespace ros_layer
}  // namespace mass_spring_sim
