// Contact between bodies and of a body with itself (body_contact.h).
#include "body_contact.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "contact_point.h"

namespace mass_spring_sim {

namespace {

using Eigen::Vector3d;

// At most this many hash cells per box: a triangle stretched across the scene (a blow-up about
// to be rolled back) must not stall the step; its far cells are then not searched.
constexpr long kMaxCellsPerBox = 4096;

struct Cells {
  long lo[3], hi[3];
  long count() const { return (hi[0] - lo[0] + 1) * (hi[1] - lo[1] + 1) * (hi[2] - lo[2] + 1); }
};

Cells cells_of(const Vector3d& lo, const Vector3d& hi, double cell) {
  Cells c;
  for (int a = 0; a < 3; ++a) {
    c.lo[a] = static_cast<long>(std::floor(lo[a] / cell));
    c.hi[a] = static_cast<long>(std::floor(hi[a] / cell));
  }
  return c;
}

std::uint32_t slot_of(long i, long j, long k, std::uint32_t mask) {
  // The primes of Teschner et al. (2003), "Optimized spatial hashing for collision detection".
  const auto h = static_cast<std::uint64_t>(i * 73856093L) ^
                 static_cast<std::uint64_t>(j * 19349663L) ^
                 static_cast<std::uint64_t>(k * 83492791L);
  return static_cast<std::uint32_t>(h) & mask;
}

template <typename F>
void for_cells(const Cells& c, F f) {
  if (c.count() <= 0 || c.count() > kMaxCellsPerBox) return;
  for (long i = c.lo[0]; i <= c.hi[0]; ++i)
    for (long j = c.lo[1]; j <= c.hi[1]; ++j)
      for (long k = c.lo[2]; k <= c.hi[2]; ++k) f(i, j, k);
}

// One node against one triangle, as body_contact.h says. Returns whether it corrected them.
class Pair {
 public:
  // `before`: the positions one step back as the step left them, before any correction: the
  // side a node came from is judged on them (a correction moves x_prev, and would move it).
  Pair(const Model& m, const std::vector<std::uint8_t>& fixed, const Matrix3Xd& before, State* s)
      : model_(m), fixed_(fixed), before_(before), s_(s) {}

  // `on_node`, `on_triangle`: the changes of m (x - x_prev) the response made [kg m], of the
  // node and of the triangle's corners together.
  bool resolve(int p, const std::array<int, 3>& tri, double thickness, double mu_s, double mu_k,
               Vector3d* on_node, Vector3d* on_triangle) {
    const auto& x = s_->x;
    const auto& xp = before_;
    Vector3d n_now = (x.col(tri[1]) - x.col(tri[0])).cross(x.col(tri[2]) - x.col(tri[0]));
    Vector3d n_prev = (xp.col(tri[1]) - xp.col(tri[0])).cross(xp.col(tri[2]) - xp.col(tri[0]));
    if (!(n_now.norm() > 0.0) || !(n_prev.norm() > 0.0)) return false;  // degenerate
    n_now.normalize();
    n_prev.normalize();
    const double s_now = (x.col(p) - x.col(tri[0])).dot(n_now);
    const double s_prev = (xp.col(p) - xp.col(tri[0])).dot(n_prev);
    std::array<double, 3> w;
    Vector3d normal;
    double depth = 0.0;
    // Crossed the triangle's plane during the step, inside it (where the node's path meets the
    // plane now): back to the side it came from, however far it went.
    const Vector3d through = xp.col(p) + (x.col(p) - xp.col(p)) * (s_prev / (s_prev - s_now));
    if (s_now * s_prev < 0.0 &&
        barycentric(through, x.col(tri[0]), x.col(tri[1]), x.col(tri[2]), &w)) {
      for (double& wk : w) wk = std::max(wk, 0.0);
      const double sum = w[0] + w[1] + w[2];
      for (double& wk : w) wk /= sum;
      normal = s_prev > 0.0 ? n_now : Vector3d(-n_now);
      depth = thickness + std::abs(s_now);
    } else {
      bool inside = false;
      const Vector3d q =
          closest_on_triangle(x.col(p), x.col(tri[0]), x.col(tri[1]), x.col(tri[2]), &w, &inside);
      const Vector3d r = x.col(p) - q;
      const double d = r.norm();
      if (d >= thickness) return false;
      normal = d > 1e-12 ? Vector3d(r / d) : (s_prev >= 0.0 ? n_now : Vector3d(-n_now));
      depth = thickness - d;
    }
    // The relative motion: the node minus its point on the triangle.
    ContactStencil c;
    c.count = 4;
    c.id[0] = p;
    c.b[0] = 1.0;
    for (int k = 0; k < 3; ++k) c.id[k + 1] = tri[k], c.b[k + 1] = -w[k];
    if (!weigh_contact(model_, fixed_, &c)) return false;
    push_contact(c, depth, normal, s_);  // apart by `depth`, x and x_prev together
    const auto momentum = [&](int k) -> Vector3d {
      return model_.mass[c.id[k]] * (s_->x.col(c.id[k]) - s_->x_prev.col(c.id[k]));
    };
    const Vector3d node_before = momentum(0);
    const Vector3d triangle_before = momentum(1) + momentum(2) + momentum(3);
    take_contact_approach(c, normal, mu_s, mu_k, s_);
    *on_node = momentum(0) - node_before;
    *on_triangle = momentum(1) + momentum(2) + momentum(3) - triangle_before;
    return true;
  }

 private:
  const Model& model_;
  const std::vector<std::uint8_t>& fixed_;
  const Matrix3Xd& before_;
  State* s_;
};

void prepare(const Model& model, const std::vector<int>& live, BodyContactScratch* sc) {
  if (!sc->node_body.empty()) return;
  sc->node_body.assign(static_cast<std::size_t>(model.node_count()), 0);
  for (std::size_t b = 0; b < model.bodies.size(); ++b) {
    const Body& body = model.bodies[b];
    for (int n = 0; n < body.node_count; ++n)
      sc->node_body[static_cast<std::size_t>(body.first_node + n)] = static_cast<int>(b);
  }
  // Cells about one triangle edge wide (the mean at rest), at least twice the thickness.
  double sum = 0.0;
  for (int t : live) {
    const auto& tri = model.triangles[static_cast<std::size_t>(t)];
    for (int e = 0; e < 3; ++e) {
      sum += (model.initial_positions.col(tri[e]) - model.initial_positions.col(tri[(e + 1) % 3]))
                 .norm();
    }
  }
  const double mean = live.empty() ? 0.0 : sum / (3.0 * static_cast<double>(live.size()));
  sc->cell_m = std::max(mean, 2.0 * model.settings.contact.thickness_m);
  std::size_t slots = 1;
  while (slots < 4 * std::max<std::size_t>(model.triangles.size(), 1)) slots *= 2;
  sc->slot_start.assign(slots + 1, 0);
  sc->seen.assign(model.triangles.size(), -1);
  sc->box_lo.assign(model.triangles.size(), Vector3d::Zero());
  sc->box_hi.assign(model.triangles.size(), Vector3d::Zero());
}

// The triangles' boxes (now and one step back, grown by the thickness) into the hash.
void build_hash(const Model& model, const std::vector<int>& live, const State& s,
                BodyContactScratch* sc) {
  const double h = model.settings.contact.thickness_m;
  const auto mask = static_cast<std::uint32_t>(sc->slot_start.size() - 2);
  sc->cell_key.clear();
  sc->entry_triangle.clear();
  for (int t : live) {
    const auto& tri = model.triangles[static_cast<std::size_t>(t)];
    Vector3d lo = s.x.col(tri[0]), hi = lo;
    for (int c = 0; c < 3; ++c) {
      lo = lo.cwiseMin(s.x.col(tri[c])).cwiseMin(s.x_prev.col(tri[c]));
      hi = hi.cwiseMax(s.x.col(tri[c])).cwiseMax(s.x_prev.col(tri[c]));
    }
    const Vector3d grow = Vector3d::Constant(h);
    sc->box_lo[static_cast<std::size_t>(t)] = lo - grow;
    sc->box_hi[static_cast<std::size_t>(t)] = hi + grow;
    for_cells(cells_of(lo - grow, hi + grow, sc->cell_m), [&](long i, long j, long k) {
      sc->cell_key.push_back(slot_of(i, j, k, mask));
      sc->entry_triangle.push_back(t);
    });
  }
  std::fill(sc->slot_start.begin(), sc->slot_start.end(), 0);
  for (std::uint32_t key : sc->cell_key) ++sc->slot_start[key + 1];
  for (std::size_t k = 1; k < sc->slot_start.size(); ++k)
    sc->slot_start[k] += sc->slot_start[k - 1];
  sc->sorted.resize(sc->entry_triangle.size());
  for (std::size_t e = 0; e < sc->cell_key.size(); ++e)
    sc->sorted[static_cast<std::size_t>(sc->slot_start[sc->cell_key[e]]++)] = sc->entry_triangle[e];
  // slot_start[k] is now the end of slot k: shifted back to the starts.
  for (std::size_t k = sc->slot_start.size() - 1; k > 0; --k)
    sc->slot_start[k] = sc->slot_start[k - 1];
  sc->slot_start[0] = 0;
}

// One pair's force [N] on a body, at `at`, into what the other body put on it.
void add_load(const Vector3d& force, const Vector3d& at, ContactLoad* load) {
  load->force += force;
  load->moment += at.cross(force);
  ++load->nodes;
}

}  // namespace

void apply_body_contact(const Model& model, const std::vector<int>& live_triangles,
                        const std::vector<std::uint8_t>& fixed, double per_displacement,
                        State* state, std::unique_ptr<BodyContactScratch>* scratch,
                        std::vector<ContactLoad>* loads, std::vector<int>* touched) {
  if (!*scratch) *scratch = std::make_unique<BodyContactScratch>();
  BodyContactScratch* sc = scratch->get();
  const BodyContact& c = model.settings.contact;
  const std::size_t bodies = model.bodies.size();
  loads->assign(bodies * bodies, ContactLoad{});
  prepare(model, live_triangles, sc);
  build_hash(model, live_triangles, *state, sc);
  std::fill(sc->seen.begin(), sc->seen.end(), -1);
  const auto mask = static_cast<std::uint32_t>(sc->slot_start.size() - 2);
  sc->before = state->x_prev;  // no allocation once warm: the same size every step
  Pair pair(model, fixed, sc->before, state);
  sc->contacts = 0;
  for (int p = 0; p < model.node_count(); ++p) {
    if (!state->alive[static_cast<std::size_t>(p)]) continue;
    const int body = sc->node_body[static_cast<std::size_t>(p)];
    const Vector3d lo = state->x.col(p).cwiseMin(state->x_prev.col(p));
    const Vector3d hi = state->x.col(p).cwiseMax(state->x_prev.col(p));
    for_cells(cells_of(lo, hi, sc->cell_m), [&](long i, long j, long k) {
      const std::uint32_t slot = slot_of(i, j, k, mask);
      for (int e = sc->slot_start[slot]; e < sc->slot_start[slot + 1]; ++e) {
        const int t = sc->sorted[static_cast<std::size_t>(e)];
        if (sc->seen[static_cast<std::size_t>(t)] == p) continue;
        sc->seen[static_cast<std::size_t>(t)] = p;
        // The boxes first: most candidates share only a hash slot or a neighbouring cell.
        const Vector3d& tlo = sc->box_lo[static_cast<std::size_t>(t)];
        const Vector3d& thi = sc->box_hi[static_cast<std::size_t>(t)];
        if ((hi.array() < tlo.array()).any() || (lo.array() > thi.array()).any()) continue;
        const auto& tri = model.triangles[static_cast<std::size_t>(t)];
        if (tri[0] == p || tri[1] == p || tri[2] == p) continue;
        const bool same = sc->node_body[static_cast<std::size_t>(tri[0])] == body;
        if (same ? !c.self : !c.bodies) continue;
        Vector3d on_node, on_triangle;
        if (pair.resolve(p, tri, c.thickness_m, c.friction_static, c.friction_kinetic, &on_node,
                         &on_triangle)) {
          ++sc->contacts;
          touched->push_back(p);
          for (int corner : tri) touched->push_back(corner);
          if (!same) {
            const auto other =
                static_cast<std::size_t>(sc->node_body[static_cast<std::size_t>(tri[0])]);
            const auto mine = static_cast<std::size_t>(body);
            add_load(per_displacement * on_node, state->x.col(p), &(*loads)[other * bodies + mine]);
            add_load(per_displacement * on_triangle, state->x.col(p),
                     &(*loads)[mine * bodies + other]);
          }
        }
      }
    });
  }
}

}  // namespace mass_spring_sim
