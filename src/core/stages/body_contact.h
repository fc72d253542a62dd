// Contact between bodies and of a body with itself (scene key contact: {self, bodies, thickness,
// friction}): a stage over (Model, State) that World::step runs after every step when the scene
// declares it, after obstacle contact.
//
// Every live node is kept at least `thickness` from every live triangle it may touch (its own
// body's with self, the other bodies' with bodies; never a triangle it is a corner of). A
// spatial hash of the triangles' boxes (swept over the step, grown by the thickness), rebuilt
// every step, gives each node its candidates. A node closer than the thickness, or one that
// crossed a triangle's plane inside it during the step (its side one step back, judged on the
// positions before any correction of this step, is the side it is put back on: a drag cannot
// tunnel through), is moved apart with the triangle's corners,
// each by its inverse mass and barycentric weight (a prescribed node does not move): positions
// and those one step back together, so that the correction adds no velocity. Then their
// approach along the normal is taken out (inelastic), and friction takes at most mu times that
// impulse of their relative motion along the surface, as for obstacles (contact.h). Corrections
// are applied node by node in index order: deterministic, one thread.
//
// What each body put on each other body in the step is kept (ContactLoad, as an obstacle's): the
// force [N] that made the step displacement changes of the other body's nodes, its moment about
// the world's origin (at the pair's node), and the pairs between the two. A body's contact with
// itself is inside it and not kept.
//
// Left out: edge-edge proximity (two edges crossing between nodes), a full continuous test for
// triangles that move fast (the crossing test uses the triangle's plane now and a step back).
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <vector>

#include "mass_spring_sim/core/model.h"
#include "mass_spring_sim/core/world.h"
#include "mass_spring_sim/core/world_state.h"

namespace mass_spring_sim {

// What the stage keeps between steps (no allocation once warm).
struct BodyContactScratch {
  std::vector<int> node_body;           // body of each node, shape N
  std::vector<std::uint32_t> cell_key;  // per (triangle, cell) entry: its hash slot
  std::vector<int> entry_triangle;
  std::vector<int> slot_start;  // counting sort of the entries by slot, size slots + 1
  std::vector<int> sorted;      // triangles by slot
  std::vector<int> seen;        // last node that tested each triangle
  Matrix3Xd before;             // x_prev before this step's corrections
  std::vector<Eigen::Vector3d> box_lo, box_hi;  // per triangle: its swept box, grown
  double cell_m = 0.0;
  int contacts = 0;  // node-triangle pairs corrected in the last step
};

// `live_triangles`: indices into model.triangles; `fixed`: shape N, 1 for a prescribed node;
// `per_displacement`: contact_force_per_displacement() of the step just taken (contact.h);
// `scratch`: made in the first step. `loads` (bodies x bodies, [from * bodies + to]) receives
// what each body put on each other.
void apply_body_contact(const Model& model, const std::vector<int>& live_triangles,
                        const std::vector<std::uint8_t>& fixed, double per_displacement,
                        State* state, std::unique_ptr<BodyContactScratch>* scratch,
                        std::vector<ContactLoad>* loads, std::vector<int>* touched);

}  // namespace mass_spring_sim
