// mass_spring_node: a mass-spring world with rviz markers, services and interactive markers.
// All the work is in SimulationNode (src/ros/node.h).
#include <ros/ros.h>

#include "node.h"
#include "shutdown.h"

int main(int argc, char** argv) {
  namespace rl = mass_spring_sim::ros_layer;
  // Our own SIGINT / SIGTERM handlers (shutdown.h): the loop stops between two substeps and the
  // node is torn down here, on this thread, before ROS shuts down.
  ros::init(argc, argv, "mass_spring_node", ros::init_options::NoSigintHandler);
  rl::install_shutdown_handlers();
  int rc = 0;
  {
    rl::SimulationNode node{ros::NodeHandle(), ros::NodeHandle("~")};
    if (const mass_spring_sim::Status st = node.init(); !st) {
      ROS_FATAL("mass_spring_node: %s", st.message.c_str());
      rc = 1;
    } else {
      node.run();
    }
  }
  ros::shutdown();
  return rc;
}
