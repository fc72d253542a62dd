// The only translation unit that names the generated message mass_spring_sim::State: it must not
// include any core header (the core has its own mass_spring_sim::State).
#include "state_message.h"

#include "mass_spring_sim/State.h"

namespace mass_spring_sim {
namespace ros_layer {

void StatePublisher::advertise(ros::NodeHandle& nh, const std::string& topic, int queue_size) {
  pub_ = nh.advertise<mass_spring_sim::State>(topic, static_cast<std::uint32_t>(queue_size));
}

std::uint32_t StatePublisher::publish(const StateSnapshot& s, const ros::Time& stamp) {
  mass_spring_sim::State msg;
  msg.header.seq = seq_++;
  msg.header.stamp = stamp;
  msg.header.frame_id = s.frame_id;
  msg.body_names = s.body_names;
  msg.body_first_node.assign(s.body_first_node.begin(), s.body_first_node.end());
  msg.body_node_count.assign(s.body_node_count.begin(), s.body_node_count.end());
  const auto n = static_cast<std::size_t>(s.x.cols());
  msg.positions.resize(n);
  msg.velocities.resize(n);
  msg.pinned.resize(n);
  msg.grabbed.resize(n);
  msg.alive.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const auto c = static_cast<Eigen::Index>(i);
    msg.positions[i].x = s.x(0, c);
    msg.positions[i].y = s.x(1, c);
    msg.positions[i].z = s.x(2, c);
    msg.velocities[i].x = s.v(0, c);
    msg.velocities[i].y = s.v(1, c);
    msg.velocities[i].z = s.v(2, c);
    msg.pinned[i] = s.pinned[i] != 0;
    msg.grabbed[i] = s.grabbed[i] != 0;
    msg.alive[i] = s.alive[i] != 0;
  }
  msg.kinetic_energy = s.diag.kinetic_energy_j;
  msg.potential_energy = s.diag.potential_energy_j();
  msg.elastic_energy = s.diag.elastic_energy_j;
  msg.max_strain = s.diag.max_strain;
  msg.live_nodes = static_cast<std::uint32_t>(s.diag.live_nodes);
  msg.live_springs = static_cast<std::uint32_t>(s.diag.live_springs);
  msg.sim_time = s.diag.time_s;
  msg.step = s.diag.steps;
  msg.time_step = s.time_step_s;
  msg.critical_time_step = s.critical_time_step_s;
  msg.substeps = s.loop.substeps;
  msg.outer_step = s.loop.outer_step_s;
  msg.real_time_factor = s.loop.real_time_factor;
  msg.paused = s.loop.paused;
  msg.instability_events = static_cast<std::uint32_t>(s.instability_events);
  msg.state_hash = s.state_hash;
  pub_.publish(msg);
  return ros::serialization::serializationLength(msg);
}

}  // namespace ros_layer
}  // namespace mass_spring_sim
