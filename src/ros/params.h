// Parameters of mass_spring_node: one struct, units in the names, defaults in one place, one
// validate(). ROS parameters are read onto the defaults, then validated
// once; an error names the parameter and the value.
#pragma once

#include <ros/node_handle.h>

#include <string>
#include <vector>

#include "mass_spring_sim/core/checks.h"

namespace mass_spring_sim {
namespace ros_layer {

struct NodeParams {
  std::string scene_path;             // ~scene; empty: the package's config/cloth.yaml
  std::string frame_id;               // ~frame_id; empty: the scene's frame
  // ~replay: a bag with a recorded ~events stream; the node applies its commands at their step
  // indices instead of taking commands (SimulationNode::replay_due). Empty: a live session.
  std::string replay_bag;
  // ~isa: the instruction-set level of the kernels (baseline, avx2, avx512; core/isa.h), at most
  // the CPU's. Empty: the CPU's best, or MASS_SPRING_SIM_ISA.
  std::string isa;
  // ~state_dir: where ~save_state and ~load_state files live. Empty: $ROS_HOME, else ~/.ros.
  std::string state_dir;
  double markers_rate_hz = 30.0;      // ~markers_rate (wall clock); 0 disables markers
  double state_rate_hz = 100.0;       // ~state_rate (wall clock); 0 disables ~state and tf
  // ~reaction_rate (wall clock): the ~reaction topics' own rate, up to one message per outer
  // step (a force-feedback loop: 1000 at the default outer step); 0: with ~state.
  double reaction_rate_hz = 0.0;
  double outer_step_s = 0.001;        // ~outer_step: simulated time per loop iteration
  double real_time_factor = 1.0;      // ~real_time_factor; 0 runs as fast as possible
  bool publish_clock = false;         // ~publish_clock: publish /clock from simulated time
  // ~clock_start: the first /clock value [s]. Must be above 1 s: the interactive-marker server
  // drops feedback while ROS time is under 1 s.
  double clock_start_s = 2.0;
  double interaction_rate_hz = 20.0;  // ~interaction_rate: click-target refresh (wall clock)
  int max_pin_handles = 16;           // ~max_pin_handles: interactive markers for pins (few!)
  double strain_color_scale = 0.05;   // ~strain_color_scale: |strain| drawn fully red / blue
  // ~marker_springs, ~marker_nodes: the <body>/springs and <body>/nodes lists. Unset, they are
  // drawn while the scene has at most ~marker_detail_nodes nodes; above, only the surface, the
  // pinned and the grabbed nodes (marker_detail below).
  bool marker_springs = true;
  bool marker_nodes = true;
  bool marker_springs_set = false, marker_nodes_set = false;
  int marker_detail_nodes = 5000;     // ~marker_detail_nodes
  bool marker_contacts = false;       // ~marker_contacts: the contacts list (markers.h)
  bool start_paused = false;          // ~start_paused
  // ~drag_mode: how the Interact tool drags (drag_geometry.h): "offset" (the node nearest the
  // point under the cursor follows the pointer's displacement) or "paper" (the node nearest the
  // ray from the camera through the pointer is moved to the pointer).
  std::string drag_mode = "offset";
  // ~camera_frame: with drag_mode paper, the tf frame whose origin is rviz's camera (rviz does
  // not publish it: the launch files publish one for their shipped view).
  std::string camera_frame = "rviz_camera";

  // What ~load_scene may read (file_access.h). ~scene_dirs: the directories it may read from
  // (default: the package's config/); the directory of the ~scene the node started with is
  // always allowed too. Read once at start: setting them later widens nothing.
  std::vector<std::string> scene_dirs;
  bool scene_dirs_set = false;        // ~scene_dirs was given (else the default)
  bool scene_dirs_malformed = false;  // ~scene_dirs is neither a string nor a list of strings
  // Size limits of any scene the node builds (core SceneLimits, checked before allocating) and
  // of a scene file ~load_scene reads, so that a request cannot exhaust memory.
  int max_nodes = 1000000;            // ~max_nodes, whole scene
  int max_springs = 5000000;          // ~max_springs, whole scene
  int max_scene_bytes = 64 << 20;     // ~max_scene_bytes [bytes] of a ~load_scene file

  Status validate() const;
};

// Reads every private parameter onto the defaults (does not validate).
NodeParams read_params(const ros::NodeHandle& private_nh);

// What the markers of a scene of `nodes` nodes draw besides the surface, the pinned and the
// grabbed nodes: the springs and the nodes as ~marker_springs and ~marker_nodes say or, where
// unset, while nodes <= ~marker_detail_nodes. `why`: the choice in words, for /diagnostics.
struct MarkerDetail {
  bool springs = true, nodes = true;
  std::string why;
};
MarkerDetail marker_detail(const NodeParams& params, int nodes);

// "package://pkg/rest" -> <path of pkg>/rest; other paths unchanged. Empty on an unknown package.
std::string resolve_path(const std::string& path);

// The package's config/ directory and its cloth.yaml.
std::string default_scene_dir();
std::string default_scene_path();

}  // namespace ros_layer
}  // namespace mass_spring_sim
