#include "conversions.h"

#include <cmath>
#include <sstream>

namespace mass_spring_sim {
namespace ros_layer {

Status check_pose(const geometry_msgs::Pose& pose, const std::string& field) {
  if (Status st = check_position(to_eigen(pose.position), field + ".position"); !st) return st;
  const auto& q = pose.orientation;
  const double norm = std::sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w);
  if (!(std::abs(norm - 1.0) <= 1e-3)) {  // also false for NaN
    std::ostringstream m;
    m << field << ".orientation: must be a unit quaternion, got (" << q.x << ", " << q.y << ", "
      << q.z << ", " << q.w << ")";
    return Status::error(m.str());
  }
  return Status::success();
}

Event to_message(const SessionEvent& e) {
  Event msg;
  msg.header.seq = e.seq;
  msg.what = e.what;
  msg.body = e.body;
  msg.nodes = e.nodes;
  for (const Eigen::Vector3d& p : e.targets) msg.targets.push_back(to_point(p));
  msg.values = e.values;
  msg.detail = e.detail;
  msg.step = e.step;
  msg.sim_time = e.sim_time_s;
  msg.state_hash = e.state_hash;
  return msg;
}

SessionEvent from_message(const Event& msg) {
  SessionEvent e;
  e.seq = msg.header.seq;
  e.what = msg.what;
  e.body = msg.body;
  e.nodes.assign(msg.nodes.begin(), msg.nodes.end());
  for (const auto& p : msg.targets) e.targets.push_back(to_eigen(p));
  e.values = msg.values;
  e.detail = msg.detail;
  e.step = msg.step;
  e.sim_time_s = msg.sim_time;
  e.state_hash = msg.state_hash;
  return e;
}

std::vector<int> node_to_body(const Model& model) {
  std::vector<int> out(static_cast<std::size_t>(model.node_count()), -1);
  for (std::size_t b = 0; b < model.bodies.size(); ++b) {
    const Body& body = model.bodies[b];
    for (int n = 0; n < body.node_count; ++n)
      out[static_cast<std::size_t>(body.first_node + n)] = static_cast<int>(b);
  }
  return out;
}

bool fill_snapshot(const World& world, const LoopInfo& loop, const std::string& frame_id,
                   StateSnapshot& out) {
  const Model& model = world.model();
  const State& s = world.state();
  if (!s.x.allFinite() || !s.v.allFinite()) return false;

  out.frame_id = frame_id;
  out.body_names.clear();
  out.body_first_node.clear();
  out.body_node_count.clear();
  for (const Body& body : model.bodies) {
    out.body_names.push_back(body.name);
    out.body_first_node.push_back(body.first_node);
    out.body_node_count.push_back(body.node_count);
  }
  out.x = s.x;  // no allocation once sized: same N every time
  out.v = s.v;
  out.pinned = s.pinned;
  out.grabbed = s.grabbed;
  out.alive = s.alive;
  out.diag = world.diagnostics();
  out.instability_events = world.instability_events();
  out.state_hash = world.state_hash();
  out.time_step_s = world.time_step_s();
  out.critical_time_step_s = world.critical_time_step_s();
  out.loop = loop;
  const Diagnostics& d = out.diag;
  const double scalars[] = {d.kinetic_energy_j,   d.elastic_energy_j, d.gravitational_energy_j,
                            d.max_strain,         d.time_s,           out.time_step_s,
                            loop.real_time_factor};
  for (double v : scalars)
    if (!std::isfinite(v)) return false;
  return !std::isnan(out.critical_time_step_s);
}

}  // namespace ros_layer
}  // namespace mass_spring_sim
