// Contact with the scene's obstacles (planes, spheres, capsules at their current poses): a stage
// over (Model, State) that World::step runs after every step when the scene has obstacles.
// Each free node found inside an obstacle is put back on its surface along the outward normal,
// its motion into the obstacle is removed (inelastic, per node), and with the obstacle's
// friction (scene key friction) its motion along the surface is reduced by at most mu times that
// normal impulse (Coulomb: it sticks below mu_static times it, slides with mu_kinetic above).
// A sphere or capsule with the scene key surface is then also tested against the bodies' live
// triangles: each triangle found inside is held, with its corners in the same terms
// (contact_point.h), on the plane tangent to the obstacle where the triangle was one step back
// (at its point nearest the axis, or at both ends of the part of the axis over it), so that a
// tool thinner than the node spacing does not pass between the nodes. The triangles in contact
// share corners: their pushes and approaches are solved together (projected Gauss-Seidel, each
// contact's accumulated push and approach kept at or above zero). Left out: a triangle that crosses
// the axis within one step is pushed to the nearer side, not necessarily the one it came from;
// edges of bodies without triangles (ropes) are not tested.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <vector>

#include "mass_spring_sim/core/integrator.h"
#include "mass_spring_sim/core/model.h"
#include "mass_spring_sim/core/world_state.h"
#include "mass_spring_sim/core/unaligned.h"
#include "mass_spring_sim/core/world.h"
#include "contact_point.h"

namespace mass_spring_sim {

// The force per kg that changes a node's step displacement x - x_prev by 1 m [1/s^2]: 1 / dt^2,
// and under central difference with environment damping c (1 + c dt / 2) / dt^2 (the scheme's
// denominator, central_difference.cpp).
double contact_force_per_displacement(IntegratorType integrator, double c_per_s, double dt_s);

// A triangle of a body held on an obstacle's surface in this step: its point at the weights
// `stencil.b` kept on the plane normal . q >= offset.
struct SurfaceContact {
  int triangle = 0;  // model.triangles index
  ContactStencil stencil;
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // outward, unit
  double offset = 0.0;                                // [m]
  double pushed = 0.0;  // accumulated push along the normal in this step [m], >= 0
  double taken = 0.0;   // accumulated approach taken out of the step displacement [m], >= 0
  // Accumulated motion along the surface taken out by friction [m], |held| <= mu taken.
  Eigen::Vector3d held = Eigen::Vector3d::Zero();
  Eigen::Vector3d from[3];  // the corners' x_prev when it was found (where they were)
};

// What the surface passes keep between steps (World holds it once a scene has an obstacle with
// surface; it grows while a body has more triangles near an obstacle, or in contact, than in any
// step before).
struct SurfaceContactScratch {
  std::vector<int> candidates;  // the triangles near the obstacle in the first round
  std::vector<SurfaceContact> contacts;
};

// Sorts the stages' touched nodes and keeps each once, in place (no allocation).
void sort_contact_nodes(std::vector<int>* nodes);

// `poses`: one per obstacle, applied to its scene shape; `fixed`: shape N, 1 for a prescribed
// node (left where it is held); `live_triangles`: model.triangles indices, ascending (read only
// for obstacles with surface); `per_displacement`: contact_force_per_displacement() of the
// step just taken, `dt_s` its step. `loads` (bodies x obstacles, [body * obstacles + obstacle])
// receives what each body put on each obstacle in this step. `surface`: the surface passes'
// scratch, made (and its candidates reserved for every triangle) in the first step that has an
// obstacle with surface.
void apply_obstacle_contact(const Model& model, const std::vector<Pose3d>& poses,
                            const std::vector<std::uint8_t>& fixed,
                            const std::vector<int>& live_triangles, double per_displacement,
                            double dt_s, State* state, std::vector<ContactLoad>* loads,
                            std::vector<int>* touched,
                            std::unique_ptr<SurfaceContactScratch>* surface);

}  // namespace mass_spring_sim
