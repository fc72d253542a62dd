// rviz markers of a world: per body, stable namespaces and ids (id 0 in each namespace):
//   <body>/springs  LINE_LIST, one segment per live spring, coloured by strain
//                   (blue compressed, white at rest, red stretched)
//   <body>/surface  TRIANGLE_LIST of the live surface triangles (cloth, cube, mesh: the OBJ
//                   faces or the boundary faces of the tetrahedra)
//   <body>/nodes    SPHERE_LIST of every live node
//   <body>/pinned   SPHERE_LIST of the pinned nodes, larger, in a distinct colour
//   <body>/grabbed  SPHERE_LIST of the grabbed nodes, highlighted
//   contacts        SPHERE_LIST of the nodes in contact in the last step (World::contact_nodes),
//                   red, only with ~marker_contacts (one list for the scene, after the bodies')
// A list that becomes empty (all pins released, everything cut) is sent as DELETE, so cut parts
// disappear. Read-only, no physics: build() reads a MarkerInput, the few arrays of a World that
// markers show, which capture() copies out on the node's loop thread so that the output thread
// (output_thread.h) can build and publish while the World steps on.
#pragma once

#include <visualization_msgs/MarkerArray.h>

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "mass_spring_sim/core/world.h"

namespace mass_spring_sim {
namespace ros_layer {

// What the markers of a World are made of, at one instant. Global node indices throughout.
struct MarkerInput {
  Matrix3Xd x;                                // positions [m], 3 x N
  std::vector<std::uint8_t> alive, pinned, grabbed;  // shape N
  std::vector<int> spring_i, spring_j;               // the live springs' ends, shape S'
  std::vector<double> rest_length_m;                 // their l0 [m], shape S'
  std::vector<std::array<int, 3>> triangles;         // the live surface triangles
  std::vector<int> contact_nodes;                    // with style.contacts only
};

struct MarkerStyle {
  double strain_color_scale = 0.05;  // |strain| at which the colour saturates
  // The two big lists can be left out (sent as DELETE, not built, not copied): on a 128^2
  // cloth the springs are 130 000 of the 243 000 points and the nodes 16 000 more. The surface,
  // pinned and grabbed lists are always sent.
  bool springs = true;  // ~marker_springs
  bool nodes = true;    // ~marker_nodes
  bool contacts = false;  // ~marker_contacts: the `contacts` list
};

// Copies the arrays markers need out of `world` (the springs only when `style.springs`); no
// allocation once `out` is sized (same scene).
void capture(const World& world, MarkerInput& out, const MarkerStyle& style = MarkerStyle{});

class MarkerBuilder {
 public:
  // Precomputes per-body sizes (from the mean rest length) and the node -> body table.
  MarkerBuilder(const Model& model, MarkerStyle style);

  // Fills `out` with the markers of every body. `delete_all_first` prepends a DELETEALL (used
  // once after a new scene, so markers of bodies that no longer exist go away).
  // Non-finite points are left out (never published). `out` is reused: with the same scene and
  // counts, a build allocates nothing (the point and colour lists keep their capacity).
  void build(const MarkerInput& in, const std::string& frame_id, const ros::Time& stamp,
             bool delete_all_first, visualization_msgs::MarkerArray& out) const;
  // capture() then build(), for callers on the World's thread (tests).
  void build(const World& world, const std::string& frame_id, const ros::Time& stamp,
             bool delete_all_first, visualization_msgs::MarkerArray& out) const;

  // Size used for node spheres of body b [m]; the interaction layer sizes its handles with it.
  double node_diameter(int body) const { return node_diameter_m_[static_cast<std::size_t>(body)]; }
  const MarkerStyle& style() const { return style_; }

 private:
  MarkerStyle style_;
  std::vector<std::string> namespaces_;  // "<body>/springs", ... : 5 per body, in list order
  std::vector<int> node_body_;           // shape N
  std::vector<double> node_diameter_m_;  // per body
};

}  // namespace ros_layer
}  // namespace mass_spring_sim
