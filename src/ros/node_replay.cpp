// SimulationNode (node.h): ~replay reads the recorded ~events of a bag and hands them to the
// Session, which applies them at their steps (core/session.h, src/core/session_replay.cpp).
#include <rosbag/bag.h>
#include <rosbag/view.h>

#include "conversions.h"
#include "node.h"

namespace mass_spring_sim {
namespace ros_layer {

Status SimulationNode::open_replay(const std::string& path) {
  std::vector<SessionEvent> events;
  try {
    rosbag::Bag bag(path, rosbag::bagmode::Read);
    rosbag::View view(bag, rosbag::TypeQuery("mass_spring_sim/Event"));
    for (const rosbag::MessageInstance& m : view) {
      const Event::ConstPtr e = m.instantiate<Event>();
      if (e) events.push_back(from_message(*e));
    }
  } catch (const rosbag::BagException& e) {
    return Status::error("~replay: '" + path + "': " + e.what());
  }
  if (events.empty())
    return Status::error("~replay: '" + path + "': no mass_spring_sim/Event messages in the bag");
  const Status st = session_->start_replay(std::move(events), path);
  if (st) ROS_INFO("mass_spring_node: %s", st.message.c_str());
  return st;
}

}  // namespace ros_layer
}  // namespace mass_spring_sim
