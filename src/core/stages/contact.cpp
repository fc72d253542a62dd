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

// Below this depth (a fraction of the radius) a triangle point is on the surface, to rounding.
constexpr double kOnSurface = 1e-9;
// How far outside the obstacle (a fraction of its radius) a triangle is still tested against
// the plane of its contact one step back: the plane is tangent to the obstacle, so a triangle
// held on it in one step and sliding along it is outside the obstacle, by about slide^2 / 2r, in
// the next, and still pressing.
constexpr double kSkin = 0.05;

// The point of triangle `x` at the barycentric weights `w`.
Eigen::Vector3d at_weights(const std::array<double, 3>& w,
                           const std::array<Eigen::Vector3d, 3>& x) {
  return w[0] * x[0] + w[1] * x[1] + w[2] * x[2];
}

// A point of a triangle held on an obstacle: at the barycentric weights `w`, `depth` [m] inside
// the plane through the obstacle's surface with outward `normal`.
struct SurfacePoint {
  std::array<double, 3> w;
  double depth;
  Eigen::Vector3d normal;
};

// The part [lo, hi] of segment p0 + s (p1 - p0) that lies above triangle `tri` (its projection
// on the triangle's plane, unit normal `unit`, inside the triangle). False if none.
bool over_triangle(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                   const std::array<Eigen::Vector3d, 3>& tri, const Eigen::Vector3d& unit,
                   double* lo, double* hi) {
  *lo = 0.0;
  *hi = 1.0;
  for (int e = 0; e < 3; ++e) {  // inside edge e-f: m.(p(s) - tri[e]) >= 0, m toward the third
    const int f = (e + 1) % 3, g = (e + 2) % 3;
    Eigen::Vector3d m = unit.cross(tri[f] - tri[e]);
    if (m.dot(tri[g] - tri[e]) < 0.0) m = -m;
    const double alpha = m.dot(p0 - tri[e]), beta = m.dot(p1 - p0);
    if (beta > 0.0) {
      *lo = std::max(*lo, -alpha / beta);
    } else if (beta < 0.0) {
      *hi = std::min(*hi, -alpha / beta);
    } else if (alpha < 0.0) {
      return false;
    }
  }
  return *lo <= *hi;
}

// Where triangle `x` (its corners now, `xp` one step back) is inside obstacle `o` (a sphere: an
// axis of length 0): up to two points in `out`, returned their count.
// - The contact is taken where the triangle was one step back, if it was clear of the axis
//   then (more than half the radius), on planes tangent to the obstacle there. A step can take a
//   triangle a large part of a thin tool's radius in (0.85 of it in the pressed drum of
//   test_contact_surface.cpp), and the point nearest the axis of so deep a triangle, and the
//   direction to it, swing from step to step with the facets around the tool: taken there, the
//   pushes alternated sideways and kept the drum moving (docs/performance.md, "Surface contact
//   at rest").
// - Where the axis lies over the triangle, both ends of the part over it: a facet lying along a
//   tool touches it along a line, and its nearest point jumps from one end to the other with the
//   least tilt; two points hold it as the line does.
// - Otherwise its point nearest the axis then; and with the triangle deep inside one step back,
//   its point nearest the axis now, pushed out along the direction from the axis.
// - A triangle that passed the axis during the step (the axis through it, or the axis' nearest
//   point on the other side of its plane than one step back, as in body contact) goes back to
//   the side it came from, however far it went.
int surface_points(const Placed& o, const std::array<Eigen::Vector3d, 3>& x,
                   const std::array<Eigen::Vector3d, 3>& xp, SurfacePoint out[2]) {
  Eigen::Vector3d face = (x[1] - x[0]).cross(x[2] - x[0]);
  Eigen::Vector3d face_prev = (xp[1] - xp[0]).cross(xp[2] - xp[0]);
  if (!(face.norm() > 0.0) || !(face_prev.norm() > 0.0)) return 0;  // degenerate
  face.normalize();
  face_prev.normalize();
  double s = 0.0;
  bool crossing = false;
  std::array<double, 3> w;
  const double d2 = closest_segment_triangle(o.p0, o.p1, x, &s, &w, &crossing);
  const double reach = o.radius_m * (1.0 + kSkin);
  if (d2 >= reach * reach) return 0;
  const double r = o.radius_m, tolerance = kOnSurface * r;
  const Eigen::Vector3d q = at_weights(w, x), a = o.p0 + s * (o.p1 - o.p0);
  const double side = (a - q).dot(face), side_prev = (a - at_weights(w, xp)).dot(face_prev);
  const bool inside = d2 < r * r;
  if (inside && (crossing || side * side_prev < 0.0)) {
    // Off the side the axis was on one step back (with none, the nearer side); through, clear
    // of the part of the axis on the side it goes to.
    const double above = std::max((o.p0 - q).dot(face), (o.p1 - q).dot(face));
    const double below = std::max((q - o.p0).dot(face), (q - o.p1).dot(face));
    const bool up = side_prev != 0.0 ? side_prev < 0.0 : above <= below;
    out[0] = {w, r + (crossing ? std::max(0.0, up ? above : below) : std::abs(side)),
              up ? face : Eigen::Vector3d(-face)};
    return 1;
  }
  // One step back: the part of the axis over the triangle, clear of its plane on one side.
  double lo = 0.0, hi = 0.0;
  if (over_triangle(o.p0, o.p1, xp, face_prev, &lo, &hi)) {
    const Eigen::Vector3d d = o.p1 - o.p0;
    const double h_lo = face_prev.dot(o.p0 + lo * d - xp[0]);
    const double h_hi = face_prev.dot(o.p0 + hi * d - xp[0]);
    if (h_lo * h_hi > 0.0 && std::min(std::abs(h_lo), std::abs(h_hi)) > 0.5 * r) {
      const Eigen::Vector3d n = h_lo > 0.0 ? Eigen::Vector3d(-face_prev) : face_prev;
      int count = 0;
      for (const double at : {lo, hi}) {
        const Eigen::Vector3d axis = o.p0 + at * d;
        const double h = face_prev.dot(axis - xp[0]);
        std::array<double, 3> wk;
        barycentric(axis - h * face_prev, xp[0], xp[1], xp[2], &wk);
        for (double& v : wk) v = std::max(v, 0.0);
        const double sum = wk[0] + wk[1] + wk[2];
        for (double& v : wk) v /= sum;
        const double depth = n.dot(axis - at_weights(wk, x)) + r;
        if (depth > tolerance) out[count++] = {wk, depth, n};
        if (hi - lo <= 1e-9 || d.squaredNorm() == 0.0) break;  // one point (a sphere's centre)
      }
      return count;
    }
  }
  // Its point nearest the axis one step back, and the plane tangent to the obstacle there.
  double s_prev = 0.0;
  bool crossing_prev = false;
  std::array<double, 3> w_prev;
  const double d2_prev = closest_segment_triangle(o.p0, o.p1, xp, &s_prev, &w_prev, &crossing_prev);
  if (!crossing_prev && d2_prev > 0.25 * r * r) {
    const Eigen::Vector3d a_prev = o.p0 + s_prev * (o.p1 - o.p0);
    const Eigen::Vector3d n = (at_weights(w_prev, xp) - a_prev) / std::sqrt(d2_prev);
    const double depth = n.dot(a_prev - at_weights(w_prev, x)) + r;
    if (!(depth > tolerance)) return 0;
    out[0] = {w_prev, depth, n};
    return 1;
  }
  const double dist = std::sqrt(d2);
  if (r - dist <= tolerance) return 0;
  Eigen::Vector3d n;
  if (dist > 1e-12) {
    n = (q - a) / dist;
  } else {  // the axis touches the triangle: to the side it was on
    n = side_prev > 0.0 ? Eigen::Vector3d(-face) : face;
  }
  out[0] = {w, r - dist, n};
  return 1;
}

// Rounds of detection: after the contacts found are resolved, the triangles are tested again
// (a correction can push a neighbour in), at most this many times.
constexpr int kSurfacePasses = 4;
// Sweeps of the projected Gauss-Seidel over the contacts of a round, at most (they stop when no
// contact changes by more than kOnSurface of the radius).
constexpr int kSurfaceSweeps = 16;

// What the detection reads beside the state.
struct SurfaceScan {
  const Placed& axis;  // the obstacle's axis at its pose (a sphere's: its centre)
  const std::vector<std::uint8_t>& fixed;
  // The box the triangles are tested against (the obstacle's, grown by its radius), and the
  // wider one of the candidates for the rounds after the first (grown by `margin` more).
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

bool listed(const std::vector<SurfaceContact>& contacts, int triangle) {
  for (const SurfaceContact& c : contacts)
    if (c.triangle == triangle) return true;
  return false;
}

// Tests the triangles [first, last) (model.triangles indices, ascending) against the obstacle and
// adds each found inside, not yet in `contacts`, with the planes its points
// are to be held on (surface_points). `candidates` (if not null) receives the triangles within
// the wider box. Returns the triangles added.
int detect(const Model& model, const SurfaceScan& p, const int* first, const int* last,
           const State& state, std::vector<SurfaceContact>* contacts,
           std::vector<int>* candidates) {
  int added = 0;
  for (const int* it = first; it != last; ++it) {
    const std::array<int, 3>& tri = model.triangles[static_cast<std::size_t>(*it)];
    const std::array<Eigen::Vector3d, 3> x = {state.x.col(tri[0]), state.x.col(tri[1]),
                                              state.x.col(tri[2])};
    if (candidates) {
      if (misses(x, p.lo, p.hi, p.margin)) continue;
      candidates->push_back(*it);
    }
    if (misses(x, p.lo, p.hi, 0.0)) continue;
    const std::array<Eigen::Vector3d, 3> xp = {state.x_prev.col(tri[0]), state.x_prev.col(tri[1]),
                                               state.x_prev.col(tri[2])};
    SurfacePoint points[2];
    const int count = surface_points(p.axis, x, xp, points);
    if (count == 0 || listed(*contacts, *it)) continue;
    const std::size_t before = contacts->size();
    for (int j = 0; j < count; ++j) {
      SurfaceContact c;
      c.triangle = *it;
      c.stencil.count = 3;
      for (int k = 0; k < 3; ++k) c.stencil.id[k] = tri[k], c.stencil.b[k] = points[j].w[k];
      if (!weigh_contact(model, p.fixed, &c.stencil)) break;  // every corner held
      for (int k = 0; k < 3; ++k) c.from[k] = xp[k];
      c.normal = points[j].normal;
      c.offset = c.normal.dot(at_weights(points[j].w, x)) + points[j].depth;
      contacts->push_back(c);
    }
    added += contacts->size() > before;
  }
  return added;
}

// The contact point's distance along its normal: sum_k b[k] n.(x or x - x_prev)[id[k]].
double along(const ContactStencil& c, const Eigen::Vector3d& n, const Matrix3Xd& x,
             const Matrix3Xd* minus) {
  double sum = 0.0;
  for (int k = 0; k < c.count; ++k) {
    const Eigen::Vector3d p = minus ? Eigen::Vector3d(x.col(c.id[k]) - minus->col(c.id[k]))
                                    : Eigen::Vector3d(x.col(c.id[k]));
    sum += c.b[k] * n.dot(p);
  }
  return sum;
}

// Projected Gauss-Seidel over the contacts: each is held on its plane by a push
// accumulated over the sweeps that never goes below zero (a later sweep takes back what a
// neighbour made too much: pushes one after the other on shared corners would otherwise leave a
// triangle off the surface, pushed against its springs, which is energy the step did not have).
// The pushes move x and x_prev together (no velocity added), as for a node.
void hold_on_planes(std::vector<SurfaceContact>* contacts, double tolerance, State* state) {
  for (int sweep = 0; sweep < kSurfaceSweeps; ++sweep) {
    double largest = 0.0;
    for (SurfaceContact& c : *contacts) {
      const double gap = along(c.stencil, c.normal, state->x, nullptr) - c.offset;
      const double push = gap < 0.0 ? -gap : -std::min(gap, c.pushed);
      if (push == 0.0) continue;
      push_contact(c.stencil, push, c.normal, state);
      c.pushed += push;
      largest = std::max(largest, std::abs(push));
    }
    if (largest <= tolerance) break;
  }
}

// How far the pushes have moved any corner since the first round found it: the pushes move
// x_prev as x, and a corner's first listing saw it where the first round did (the others, where
// an earlier push had taken it: less far).
double farthest_push(const std::vector<SurfaceContact>& contacts, const State& state) {
  double farthest = 0.0;
  for (const SurfaceContact& c : contacts)
    for (int k = 0; k < c.stencil.count; ++k)
      farthest = std::max(farthest, (state.x_prev.col(c.stencil.id[k]) - c.from[k]).norm());
  return farthest;
}

// The same sweeps on the contact points' step displacements: each one's approach along its normal
// is taken out by an accumulated amount that never goes below zero (inelastic, without a
// neighbour's removal leaving it moving away); then Coulomb friction on its motion along the
// surface, at most mu times that. `load` receives minus the forces that made the corners' step
// displacement changes.
void take_approaches(std::vector<SurfaceContact>* contacts, const Obstacle& o, const Pose3d& pose,
                     double per_displacement, double dt_s, double tolerance, State* state,
                     ContactLoad* load) {
  for (int sweep = 0; sweep < kSurfaceSweeps; ++sweep) {
    double largest = 0.0;
    for (SurfaceContact& c : *contacts) {
      const ContactStencil& s = c.stencil;
      const double approach = along(s, c.normal, state->x, &state->x_prev);
      const double take = approach < 0.0 ? -approach : -std::min(approach, c.taken);
      if (take != 0.0) {
        for (int k = 0; k < s.count; ++k)
          state->x_prev.col(s.id[k]) -= take * s.b[k] * s.inv[k] * c.normal;
        c.taken += take;
        largest = std::max(largest, std::abs(take));
      }
      if (!(o.friction_static > 0.0)) continue;
      // Friction, accumulated as the approach: the motion along the surface taken out in all is
      // at most mu_static times the approach taken (it sticks), else mu_kinetic times it.
      Eigen::Vector3d r = Eigen::Vector3d::Zero();
      for (int k = 0; k < s.count; ++k)
        r += s.b[k] * (state->x.col(s.id[k]) - state->x_prev.col(s.id[k]));
      Eigen::Vector3d held = c.held + (r - r.dot(c.normal) * c.normal);
      const double slip = held.norm();
      if (slip > o.friction_static * c.taken) held *= o.friction_kinetic * c.taken / slip;
      const Eigen::Vector3d more = held - c.held;
      if (more.isZero(0.0)) continue;
      for (int k = 0; k < s.count; ++k) state->x.col(s.id[k]) -= s.b[k] * s.inv[k] * more;
      c.held = held;
      largest = std::max(largest, more.norm());
    }
    if (largest <= tolerance) break;
  }
  for (const SurfaceContact& c : *contacts) {
    const ContactStencil& s = c.stencil;
    // Node k's m (x - x_prev) changes by b[k] / total times the contact point's change.
    double share = 0.0;
    for (int k = 0; k < s.count; ++k) share += s.inv[k] > 0.0 ? s.b[k] : 0.0;
    const double mass = share / s.total;  // [kg]
    Eigen::Vector3d at = Eigen::Vector3d::Zero();
    for (int k = 0; k < s.count; ++k) at += s.b[k] * state->x.col(s.id[k]);
    const Eigen::Vector3d force = -per_displacement * mass * (c.taken * c.normal - c.held);
    load->force += force;  // on the obstacle
    load->moment += (at - pose.translation()).cross(force);
  }
  // The corners' velocities: their motion over the step, from where they were before the
  // contacts moved them (the first contact that lists a corner saw it there: the list is walked
  // backwards, so that its value is the one left). The velocity the step had computed still
  // held the approach that the contacts took out; x - x_prev no longer is the motion either,
  // since the pushes moved x_prev with x.
  for (auto it = contacts->rbegin(); it != contacts->rend(); ++it) {
    for (int k = 0; k < it->stencil.count; ++k) {
      const int n = it->stencil.id[k];
      if (it->stencil.inv[k] > 0.0) state->v.col(n) = (state->x.col(n) - it->from[k]) / dt_s;
    }
  }
}

// Obstacle `o` (a sphere or a capsule with surface) against the triangles of one body. Rounds of
// detection and projected Gauss-Seidel (at most kSurfacePasses) while a round finds a triangle
// inside that is not yet held; then the approaches. `load->triangles`: the triangles held.
// The first round tests every live triangle of the body and keeps those within two radii of the
// tested box (`candidates`); the later ones test only them while no corner has been pushed
// farther than one radius (a triangle farther out cannot have reached the box; a resting contact
// is pushed back by what the step took it in, up to about a radius), else all again: the same
// triangles are tested as by a full round each time.
void surface_contact(const Model& model, const Obstacle& o, const Placed& placed,
                     const Pose3d& pose, const Body& body, const std::vector<int>& live,
                     const std::vector<std::uint8_t>& fixed, double per_displacement, double dt_s,
                     State* state, ContactLoad* load, std::vector<int>* touched,
                     SurfaceContactScratch* scratch) {
  Placed axis = placed;  // a sphere's is its centre
  if (o.type == ObstacleType::kSphere) axis.p1 = axis.p0;
  const Eigen::Vector3d grow = Eigen::Vector3d::Constant(o.radius_m * (1.0 + kSkin));
  const SurfaceScan p{axis, fixed, axis.p0.cwiseMin(axis.p1) - grow,
                      axis.p0.cwiseMax(axis.p1) + grow, 2.0 * o.radius_m};
  const int end = body.first_triangle + body.triangle_count;
  const int* first =
      live.data() +
      (std::lower_bound(live.begin(), live.end(), body.first_triangle) - live.begin());
  const int* last = live.data() + (std::lower_bound(live.begin(), live.end(), end) - live.begin());
  std::vector<int>& candidates = scratch->candidates;
  std::vector<SurfaceContact>& contacts = scratch->contacts;
  candidates.clear();
  contacts.clear();
  const double tolerance = kOnSurface * o.radius_m;
  int found = detect(model, p, first, last, *state, &contacts, &candidates);
  for (int round = 1; found > 0; ++round) {
    hold_on_planes(&contacts, tolerance, state);
    if (round == kSurfacePasses) break;
    // Half the margin: clear of the boxes' rounding.
    const bool near = farthest_push(contacts, *state) < 0.5 * p.margin;
    found =
        detect(model, p, near ? candidates.data() : first,
               near ? candidates.data() + candidates.size() : last, *state, &contacts, nullptr);
  }
  if (contacts.empty()) return;
  take_approaches(&contacts, o, pose, per_displacement, dt_s, tolerance, state, load);
  int previous = -1;  // a triangle's points are listed together
  for (const SurfaceContact& c : contacts) {
    load->triangles += c.triangle != previous;
    previous = c.triangle;
    for (int k = 0; k < c.stencil.count; ++k)
      if (c.stencil.inv[k] > 0.0) touched->push_back(c.stencil.id[k]);
  }
}

// The surface passes' scratch, made on first use.
SurfaceContactScratch* surface_scratch(const Model& model,
                                       std::unique_ptr<SurfaceContactScratch>* scratch) {
  if (!*scratch) {
    *scratch = std::make_unique<SurfaceContactScratch>();
    (*scratch)->candidates.reserve(model.triangles.size());
  }
  return scratch->get();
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
                            double dt_s, State* state, std::vector<ContactLoad>* loads,
                            std::vector<int>* touched,
                            std::unique_ptr<SurfaceContactScratch>* surface) {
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
        surface_contact(model, o, placed, pose, body, live_triangles, fixed, per_displacement, dt_s,
                        state, &load, touched, surface_scratch(model, surface));
      }
    }
  }
}

}  // namespace mass_spring_sim
