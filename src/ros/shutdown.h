// Prompt, clean shutdown on SIGINT (Ctrl-C, roslaunch) and SIGTERM.
//
// roscpp's own SIGINT handler only requests a shutdown, which its internal thread then performs
// while the simulation thread may be in the middle of a long outer step (thousands of substeps)
// and still using publishers. Instead, main() installs these handlers (ros::init with
// ros::init_options::NoSigintHandler): a handler only sets a flag, the loop reads it between
// two substeps, returns, and main() destroys the node and calls ros::shutdown() itself, on the
// simulation thread, at a point where nothing is half done.
#pragma once

namespace mass_spring_sim {
namespace ros_layer {

// SIGINT and SIGTERM set the flag (async-signal-safe: one lock-free atomic store).
void install_shutdown_handlers();
// A signal arrived, or ROS is shutting down for another reason (rosnode kill, a node with the
// same name). Cheap: two loads; called between substeps.
bool shutdown_requested();

}  // namespace ros_layer
}  // namespace mass_spring_sim
