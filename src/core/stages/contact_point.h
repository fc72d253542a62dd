// What the contact stages share (contact.h, body_contact.h): the closest points of a triangle to
// a point and to a segment, and the response of a contact point that is a weighted sum of up to
// four nodes (a node against a triangle's point, or a triangle's point against an obstacle).
//
// The response is in the scheme's own terms, as for a single node against an obstacle: the nodes
// are moved apart by their inverse masses and their weights (a prescribed node does not move),
// positions and those one step back together, so that no velocity is added; then the approach of
// the contact point along the normal is taken out of the step displacement (inelastic), and
// Coulomb friction takes at most mu times that impulse of its motion along the surface.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <vector>

#include "mass_spring_sim/core/model.h"
#include "mass_spring_sim/core/world_state.h"

namespace mass_spring_sim {

// Closest point of triangle (a, b, c) to p and its barycentric weights `w`; `inside`: whether it
// lies inside the triangle (not on an edge or a corner).
Eigen::Vector3d closest_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                    const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                                    std::array<double, 3>* w, bool* inside);

// Barycentric weights of `p` (in the plane of a, b, c); whether it lies in the triangle or on
// its border (to rounding).
bool barycentric(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                 const Eigen::Vector3d& c, std::array<double, 3>* w);

// The closest points of segment [p0, p1] and triangle (a, b, c): the segment's at p0 + s (p1 -
// p0), s in [0, 1], the triangle's at the barycentric weights `w`. Returns the squared distance;
// `crossing`: the segment passes through the triangle (distance 0, `s` where it does).
double closest_segment_triangle(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                                const std::array<Eigen::Vector3d, 3>& tri, double* s,
                                std::array<double, 3>* w, bool* crossing);

// A contact point: its step displacement is sum_k b[k] (x - x_prev)[id[k]] over k < count.
struct ContactStencil {
  int count = 0;
  int id[4] = {0, 0, 0, 0};
  double b[4] = {0.0, 0.0, 0.0, 0.0};
  double inv[4] = {0.0, 0.0, 0.0, 0.0};  // 1/m of each node (0 if prescribed) over `total`
  double total = 0.0;                    // sum_k b[k]^2 / m [1/kg]
};

// Sets `inv` and `total` from the model's masses; `fixed` (shape N): 1 for a prescribed node.
// False when no node of the contact can move.
bool weigh_contact(const Model& model, const std::vector<std::uint8_t>& fixed, ContactStencil* c);

// Moves the contact point by `depth` along `normal` [m]: each node by its share, x and x_prev
// together (no velocity added).
void push_contact(const ContactStencil& c, double depth, const Eigen::Vector3d& normal, State* s);

// Takes out the contact point's approach along `normal` over the step and its velocity into it,
// then friction (mu_s, mu_k) on its motion along the surface. Returns the sum of m (x - x_prev)
// changes of the nodes it moved [kg m]: times contact_force_per_displacement() it is the force
// the nodes received, minus what the obstacle receives (what prescribed nodes would have taken
// is not in it: they do not move).
Eigen::Vector3d take_contact_approach(const ContactStencil& c, const Eigen::Vector3d& normal,
                                      double mu_s, double mu_k, State* s);

}  // namespace mass_spring_sim
