// The ~state publisher. The generated message type mass_spring_sim::State has the same name as
// the core's mass_spring_sim::State (world_state.h), so the message is only ever named in
// state_message.cpp, which includes no core header; everybody else goes through this interface.
#pragma once

#include <ros/node_handle.h>
#include <ros/publisher.h>
#include <ros/time.h>

#include <cstdint>
#include <string>

#include "snapshot.h"

namespace mass_spring_sim {
namespace ros_layer {

class StatePublisher {
 public:
  void advertise(ros::NodeHandle& nh, const std::string& topic, int queue_size);
  // Publishes the snapshot with `stamp` and the next sequence number (no gaps); returns the
  // message's serialised size [bytes].
  std::uint32_t publish(const StateSnapshot& snapshot, const ros::Time& stamp);
  std::uint32_t published() const { return seq_; }

 private:
  ros::Publisher pub_;
  std::uint32_t seq_ = 0;
};

}  // namespace ros_layer
}  // namespace mass_spring_sim
