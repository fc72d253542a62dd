// Obstacle contact (contact.h).
#include "contact.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "contact_point.h"

namespace mass_spring_sim {

namespace {

// An obstacle's shape at its pose, in world coordinates.
struct Placed {
  ObstacleType type;
  Eigen::Vector3d p0, p1, normal;
  double radius_m;
  double radius2_outside;  // (radius (1 + 1e-9))^2: beyond it a node is surely outside
};

Placed place(const Obstacle& o, const Pose3d& pose) {
  const double outside = o.radius_m * (1.0 + 1e-9);
  return {o.type,     pose * o.point,   pose * o.end, pose.linear() * o.normal,
          o.radius_m, outside * outside};
}

// Depth (> 0 inside) and outward unit normal of `x`.
double penetration(const Placed& o, const Eigen::Vector3d& x, Eigen::Vector3d* normal) {
  if (o.type == ObstacleType::kPlane) {
    *normal = o.normal;
    return -(x - o.p0).dot(o.normal);
  }
  Eigen::Vector3d c = o.p0;
  if (o.type == ObstacleType::kCapsule) {
    const Eigen::Vector3d ab = o.p1 - o.p0;
    const double len2 = ab.squaredNorm();
    const double t = len2 > 0.0 ? std::clamp((x - o.p0).dot(ab) / len2, 0.0, 1.0) : 0.0;
    c = o.p0 + t * ab;
  }
  const Eigen::Vector3d r = x - c;
  // Clearly outside (most nodes, most steps): no square root, no normal. The margin keeps the
  // test on the safe side of rounding: what is inside is decided as below, exactly.
  const double d2 = r.squaredNorm();
  if (d2 > o.radius2_outside) return -1.0;
  const double d = std::sqrt(d2);
  *normal = d > 1e-12 ? Eigen::Vector3d(r / d) : Eigen::Vector3d::UnitZ();
  return o.radius_m - d;
}

// Puts node n back on the surface and takes out its motion into the obstacle, then (Coulomb)
// up to mu times that of its tangential motion. Returns the change of its step displacement
// x - x_prev [m] (the impulse times dt / m).
Eigen::Vector3d respond(const Obstacle& o, double depth, const Eigen::Vector3d& normal, int n,
                        State* state) {
  // The correction moves u_t and u_{t-dt} together, so that it adds no velocity (a projection
  // that did would inject energy through the lagged damping); then the displacement into the
  // obstacle over the step is removed.
  state->x.col(n) += depth * normal;
  state->x_prev.col(n) += depth * normal;
  const double un = (state->x.col(n) - state->x_prev.col(n)).dot(normal);
  const double vn = state->v.col(n).dot(normal);
  if (vn < 0.0) state->v.col(n) -= vn * normal;
  if (un >= 0.0) return Eigen::Vector3d::Zero();  // leaving: no impulse
  state->x_prev.col(n) += un * normal;
  Eigen::Vector3d change = -un * normal;
  if (o.friction_static <= 0.0) return change;
  // Friction: the impulse along the surface is at most mu times the normal one (|un|, in the
  // same units). Below mu_static times it the node sticks (its tangential motion over the step
  // taken back); above, mu_kinetic times it is taken off. Taken from x, so that the position
  // and the velocity both lose it: it never adds motion.
  const Eigen::Vector3d tangential = state->x.col(n) - state->x_prev.col(n);
  const double slip = tangential.norm();
  if (slip <= 0.0) return change;
  const double taken = slip <= o.friction_static * -un ? slip : o.friction_kinetic * -un;
  const double fraction = std::min(1.0, taken / slip);
  state->x.col(n) -= fraction * tangential;
  const Eigen::Vector3d vt = state->v.col(n) - state->v.col(n).dot(normal) * normal;
  state->v.col(n) -= fraction * vt;
  return change - fraction * tangential;
}

// Below this depth (a fraction of the radius) a triangle point is on the surface: one that the
// node test or a neighbouring triangle has just put there, to rounding.
constexpr double kOnSurface = 1e-9;

// Where triangle `x` (its corners now, `xp` one step back) is inside obstacle `o` (a sphere: an
// axis of length 0): its point at the barycentric weights `w` is `depth` [m] inside, to leave
// along `normal`. A triangle that passed the axis during the step (the axis through it, or the
// axis' nearest point on the other side of its plane than one step back, as in body contact)
// goes back to the side it came from, however far it went.
bool surface_point(const Placed& o, const std::array<Eigen::Vector3d, 3>& x,
                   const std::array<Eigen::Vector3d, 3>& xp, std::array<double, 3>* w,
                   double* depth, Eigen::Vector3d* normal) {
  Eigen::Vector3d face = (x[1] - x[0]).cross(x[2] - x[0]);
  Eigen::Vector3d face_prev = (xp[1] - xp[0]).cross(xp[2] - xp[0]);
  if (!(face.norm() > 0.0) || !(face_prev.norm() > 0.0)) return false;  // degenerate
  face.normalize();
  face_prev.normalize();
  double s = 0.0;
  bool crossing = false;
  const double d2 = closest_segment_triangle(o.p0, o.p1, x, &s, w, &crossing);
  if (d2 >= o.radius_m * o.radius_m) return false;
  const auto at = [&](const std::array<Eigen::Vector3d, 3>& c) -> Eigen::Vector3d {
    return (*w)[0] * c[0] + (*w)[1] * c[1] + (*w)[2] * c[2];
  };
  const Eigen::Vector3d q = at(x), a = o.p0 + s * (o.p1 - o.p0);
  const double side = (a - q).dot(face), side_prev = (a - at(xp)).dot(face_prev);
  if (crossing || side * side_prev < 0.0) {
    // Off the side the axis was on one step back (with none, the nearer side); through, clear
    // of the part of the axis on the side it goes to.
    const double above = std::max((o.p0 - q).dot(face), (o.p1 - q).dot(face));
    const double below = std::max((q - o.p0).dot(face), (q - o.p1).dot(face));
    const bool up = side_prev != 0.0 ? side_prev < 0.0 : above <= below;
    *normal = up ? face : Eigen::Vector3d(-face);
    *depth = o.radius_m + (crossing ? std::max(0.0, up ? above : below) : std::abs(side));
    return true;
  }
  const double d = std::sqrt(d2);
  *depth = o.radius_m - d;
  if (*depth <= kOnSurface * o.radius_m) return false;
  if (d > 1e-12) {
    *normal = (q - a) / d;
  } else {  // the axis touches the triangle: to the side it was on
    *normal = side_prev > 0.0 ? Eigen::Vector3d(-face) : face;
  }
  return true;
}

// Triangles share corners: a correction can push a neighbour back in. The pass is repeated while
// it corrects something, at most this many times.
constexpr int kSurfacePasses = 4;

// What one pass over a body's triangles reads and writes beside the state.
struct SurfacePass {
  const Obstacle& o;
  const Placed& axis;  // its axis at its pose (a sphere's: its centre)
  const Pose3d& pose;
  const std::vector<std::uint8_t>& fixed;
  double per_displacement;
  ContactLoad* load;
  std::vector<int>* touched;
  // The box the triangles are tested against (the obstacle's, grown by its radius), and the
  // wider one of the candidates for the passes after the first (grown by `margin` more).
  Eigen::Vector3d lo, hi;
  double margin;
};

// Whether the box of triangle `x` misses [lo - grow, hi + grow].
bool misses(const std::array<Eigen::Vector3d, 3>& x, const Eigen::Vector3d& lo,
            const Eigen::Vector3d& hi, double grow) {
  const Eigen::Vector3d tlo = x[0].cwiseMin(x[1]).cwiseMin(x[2]);
  const Eigen::Vector3d thi = x[0].cwiseMax(x[1]).cwiseMax(x[2]);
  return ((tlo.array() > hi.array() + grow).any() || (thi.array() < lo.array() - grow).any());
}

// One pass of the obstacle over the triangles [first, last) (model.triangles indices,
// ascending): each triangle point found inside is put back on the surface with the triangle's
// corners (contact_point.h: by barycentric weight and inverse mass, a prescribed corner does not
// move; x and x_prev together), its approach taken out and friction applied as for a node.
// `load` receives minus the forces that made the corners' step displacement changes.
// `candidates` (if not null) receives the triangles within the wider box; `shift` is raised by
// a bound on how far any node moved. Returns the triangles it corrected.
int surface_pass(const Model& model, const SurfacePass& p, const int* first, const int* last,
                 State* state, std::vector<int>* candidates, double* shift) {
  int corrected = 0;
  for (const int* it = first; it != last; ++it) {
    const std::array<int, 3>& tri = model.triangles[static_cast<std::size_t>(*it)];
    const std::array<Eigen::Vector3d, 3> x = {state->x.col(tri[0]), state->x.col(tri[1]),
                                              state->x.col(tri[2])};
    if (candidates) {
      if (misses(x, p.lo, p.hi, p.margin)) continue;
      candidates->push_back(*it);
    }
    if (misses(x, p.lo, p.hi, 0.0)) continue;
    std::array<double, 3> w;
    double depth = 0.0;
    Eigen::Vector3d normal;
    const std::array<Eigen::Vector3d, 3> xp = {state->x_prev.col(tri[0]), state->x_prev.col(tri[1]),
                                               state->x_prev.col(tri[2])};
    if (!surface_point(p.axis, x, xp, &w, &depth, &normal)) continue;
    ContactStencil c;
    c.count = 3;
    for (int k = 0; k < 3; ++k) c.id[k] = tri[k], c.b[k] = w[k];
    if (!weigh_contact(model, p.fixed, &c)) continue;  // every corner held
    push_contact(c, depth, normal, state);
    const Eigen::Vector3d force =  // on the obstacle
        -p.per_displacement *
        take_contact_approach(c, normal, p.o.friction_static, p.o.friction_kinetic, state);
    const Eigen::Vector3d at =
        w[0] * state->x.col(tri[0]) + w[1] * state->x.col(tri[1]) + w[2] * state->x.col(tri[2]);
    p.load->force += force;
    p.load->moment += (at - p.pose.translation()).cross(force);
    ++corrected;
    double moved = 0.0;  // the farthest corner's move (push and friction)
    for (int k = 0; k < 3; ++k) moved = std::max(moved, (state->x.col(tri[k]) - x[k]).norm());
    *shift += moved;
    for (int k = 0; k < 3; ++k)
      if (c.inv[k] > 0.0) p.touched->push_back(tri[k]);
  }
  return corrected;
}

// Obstacle `o` (a sphere or a capsule with surface) against the triangles of one body: passes
// until none corrects anything (at most kSurfacePasses). `load->triangles`: those the first
// found inside. The first pass tests every live triangle of the body and keeps those within a
// radius of the tested box (`candidates`); the later ones test only them while no node has
// moved farther than half that radius in all (a triangle farther out cannot have reached the box),
// else all again: the same triangles are tested as by a full pass each time.
void surface_contact(const Model& model, const Obstacle& o, const Placed& placed,
                     const Pose3d& pose, const Body& body, const std::vector<int>& live,
                     const std::vector<std::uint8_t>& fixed, double per_displacement, State* state,
                     ContactLoad* load, std::vector<int>* touched, std::vector<int>* candidates) {
  Placed axis = placed;  // a sphere's is its centre
  if (o.type == ObstacleType::kSphere) axis.p1 = axis.p0;
  const Eigen::Vector3d grow = Eigen::Vector3d::Constant(o.radius_m);
  const SurfacePass p{o,
                      axis,
                      pose,
                      fixed,
                      per_displacement,
                      load,
                      touched,
                      axis.p0.cwiseMin(axis.p1) - grow,
                      axis.p0.cwiseMax(axis.p1) + grow,
                      o.radius_m};
  const int end = body.first_triangle + body.triangle_count;
  const int* first = live.data() + (std::lower_bound(live.begin(), live.end(),
                                                     body.first_triangle) - live.begin());
  const int* last = live.data() + (std::lower_bound(live.begin(), live.end(), end) - live.begin());
  candidates->clear();
  double shift = 0.0;
  int found = surface_pass(model, p, first, last, state, candidates, &shift);
  load->triangles += found;
  for (int pass = 1; found > 0 && pass < kSurfacePasses; ++pass) {
    const bool near = shift < 0.5 * p.margin;  // half: clear of the boxes' rounding
    found = surface_pass(model, p, near ? candidates->data() : first,
                         near ? candidates->data() + candidates->size() : last, state, nullptr,
                         &shift);
  }
}

}  // namespace

double contact_force_per_displacement(IntegratorType integrator, double c_per_s, double dt_s) {
  const double scheme =
      integrator == IntegratorType::kCentralDifference ? 1.0 + 0.5 * c_per_s * dt_s : 1.0;
  return scheme / (dt_s * dt_s);
}

void sort_contact_nodes(std::vector<int>* nodes) {
  std::sort(nodes->begin(), nodes->end());
  nodes->erase(std::unique(nodes->begin(), nodes->end()), nodes->end());
}

void apply_obstacle_contact(const Model& model, const std::vector<Pose3d>& poses,
                            const std::vector<std::uint8_t>& fixed,
                            const std::vector<int>& live_triangles, double per_displacement,
                            State* state, std::vector<ContactLoad>* loads,
                            std::vector<int>* touched, std::vector<int>* candidates) {
  // Each free node found inside an obstacle is put back on its surface along the outward normal
  // (respond). Positions are corrected every step, so the scheme's next step sees the node
  // outside. The obstacle receives minus the forces that made the changes of the nodes' step
  // displacements: m * per_displacement * change each.
  const std::size_t obstacles = model.obstacles.size();
  loads->assign(model.bodies.size() * obstacles, ContactLoad{});
  for (std::size_t k = 0; k < obstacles; ++k) {
    const Obstacle& o = model.obstacles[k];
    const Pose3d& pose = poses[k];
    const Placed placed = place(o, pose);
    for (std::size_t b = 0; b < model.bodies.size(); ++b) {
      ContactLoad& load = (*loads)[b * obstacles + k];
      const Body& body = model.bodies[b];
      for (int n = body.first_node; n < body.first_node + body.node_count; ++n) {
        if (fixed[n]) continue;
        Eigen::Vector3d normal;
        const double depth = penetration(placed, state->x.col(n), &normal);
        if (depth <= 0.0) continue;
        const Eigen::Vector3d change = respond(o, depth, normal, n, state);
        const Eigen::Vector3d force =
            -model.mass[n] * per_displacement * change;  // on the obstacle
        load.force += force;
        load.moment += (state->x.col(n) - pose.translation()).cross(force);
        ++load.nodes;
        touched->push_back(n);
      }
      if (o.surface) {
        surface_contact(model, o, placed, pose, body, live_triangles, fixed, per_displacement,
                        state, &load, touched, candidates);
      }
    }
  }
}

}  // namespace mass_spring_sim
