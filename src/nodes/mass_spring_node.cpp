// mass_spring_node: a mass-spring world with rviz markers, services and interactive markers.
// All the work is in SimulationNode (include/mass_spring_sim/ros/node.h).
#include <ros/ros.h>

#include "mass_spring_sim/ros/node.h"

int main(int argc, char** argv) {
  ros::init(argc, argv, "mass_spring_node");
  mass_spring_sim::ros_layer::SimulationNode node{ros::NodeHandle(), ros::NodeHandle("~")};
  if (const mass_spring_sim::Status st = node.init(); !st) {
    ROS_FATAL("mass_spring_node: %s", st.message.c_str());
    return 1;
  }
  node.run();
  return 0;
}
