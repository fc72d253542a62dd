// Contact with the scene's obstacles (planes, spheres, capsules at their current poses): a stage
// over (Model, State) that World::step runs after every step when the scene has obstacles.
// Each free node found inside an obstacle is put back on its surface along the outward normal,
// its motion into the obstacle is removed (inelastic, per node), and with the obstacle's
// friction (scene key friction) its motion along the surface is reduced by at most mu times that
// normal impulse (Coulomb: it sticks below mu_static times it, slides with mu_kinetic above).
// A sphere or capsule with the scene key surface is then also tested against the bodies' live
// triangles: the point of each triangle nearest its axis, found inside, is put back on the
// surface with the triangle's corners in the same terms (contact_point.h), so that a tool thinner
// than the node spacing does not pass between the nodes. Left out: a triangle that crosses the
// axis within one step is pushed to the nearer side, not necessarily the one it came from; edges
// of bodies without triangles (ropes) are not tested.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "mass_spring_sim/core/integrator.h"
#include "mass_spring_sim/core/model.h"
#include "mass_spring_sim/core/world_state.h"
#include "mass_spring_sim/core/unaligned.h"
#include "mass_spring_sim/core/world.h"

namespace mass_spring_sim {

// The force per kg that changes a node's step displacement x - x_prev by 1 m [1/s^2]: 1 / dt^2,
// and under central difference with environment damping c (1 + c dt / 2) / dt^2 (the scheme's
// denominator, central_difference.cpp).
double contact_force_per_displacement(IntegratorType integrator, double c_per_s, double dt_s);

// `poses`: one per obstacle, applied to its scene shape; `fixed`: shape N, 1 for a prescribed
// node (left where it is held); `live_triangles`: model.triangles indices, ascending (read only
// for obstacles with surface); `per_displacement`: contact_force_per_displacement() of the
// step just taken. `loads` (bodies x obstacles, [body * obstacles + obstacle]) receives what each
// body put on each obstacle in this step. `candidates`: scratch of the surface passes, kept by
// the caller between steps (not reserved: it allocates while a body has more triangles near an
// obstacle than in any step before).
// Sorts the stages' touched nodes and keeps each once, in place (no allocation).
void sort_contact_nodes(std::vector<int>* nodes);

void apply_obstacle_contact(const Model& model, const std::vector<Pose3d>& poses,
                            const std::vector<std::uint8_t>& fixed,
                            const std::vector<int>& live_triangles, double per_displacement,
                            State* state, std::vector<ContactLoad>* loads,
                            std::vector<int>* touched, std::vector<int>* candidates);

}  // namespace mass_spring_sim
