#include "fast_path/lattice_kernel.h"

#include <algorithm>

#include "fast_path/kernels.h"

#include "mass_spring_sim/core/forces.h"
#include "mass_spring_sim/core/integrator.h"
#include "fast_path/thread_team.h"

namespace mass_spring_sim {

using namespace detail;  // NOLINT: the spring rows (spring_row.h)

LatticeKernel::LatticeKernel() = default;
LatticeKernel::~LatticeKernel() = default;

void LatticeKernel::clear() {
  bodies_.clear();
  buffers_.clear();
  sweeper_.clear();
}

int LatticeKernel::families(int body) const { return bodies_[body].present_count; }

bool LatticeKernel::build(const Model& model, const Springs& active) {
  clear();
  std::vector<int> lattice_of_body(model.bodies.size(), -1);
  for (std::size_t b = 0; b < model.bodies.size(); ++b) {
    const Body& body = model.bodies[b];
    if (body.node_count == 0) continue;
    const int nx1 = body.grid[0], ny1 = body.grid[1], nz1 = body.grid[2];
    if (body.type != BodyType::kCube || nx1 < 2 || ny1 < 2 || nz1 < 2 ||
        nx1 * ny1 * nz1 != body.node_count) {
      clear();
      return false;
    }
    LatticeBody g;
    g.first_node = body.first_node;
    g.nx1 = nx1;
    g.ny1 = ny1;
    g.planes = nz1;
    g.plane = nx1 * ny1;
    // In-plane (di, dj): (1, 0), (0, 1), (1, 1), (-1, 1); across, (di, dj) in {-1, 0, 1}^2 in
    // the order f = kInPlane + 3 (dj + 1) + (di + 1).
    g.offset[0] = 1;
    g.offset[1] = nx1;
    g.offset[2] = nx1 + 1;
    g.offset[3] = nx1 - 1;
    for (int dj = -1; dj <= 1; ++dj)
      for (int di = -1; di <= 1; ++di) g.offset[kInPlane + 3 * (dj + 1) + (di + 1)] = di + dj * nx1;
    g.uniform_mass = uniform_inverse_mass(model, body, &g.inv_mass_all);
    lattice_of_body[b] = static_cast<int>(bodies_.size());
    bodies_.push_back(g);
  }
  if (bodies_.empty()) return false;
  const std::vector<int> body_of_node = owner_of_nodes(model, lattice_of_body);
  // Spring s: its body, family and slot (its first node); false if it is no lattice spring.
  const auto place = [&](int s, SpringPlace& out) {
    const int lb = body_of_node[active.i[s]];
    if (lb < 0 || body_of_node[active.j[s]] != lb) return false;
    const LatticeBody& g = bodies_[lb];
    int a = active.i[s] - g.first_node, b = active.j[s] - g.first_node;
    if (a > b) std::swap(a, b);  // the force of a spring does not depend on its orientation
    const int ia = a % g.nx1, ja = (a / g.nx1) % g.ny1, ka = a / g.plane;
    const int di = b % g.nx1 - ia, dj = (b / g.nx1) % g.ny1 - ja, dk = b / g.plane - ka;
    out.body = lb;
    out.slot = a;
    if (dk == 0) {  // a < b: dj > 0, or dj = 0 and di > 0
      if (dj == 0 && di == 1) {
        out.family = 0;
      } else if (dj == 1 && di >= -1 && di <= 1) {
        out.family = di == 0 ? 1 : di == 1 ? 2 : 3;
      } else {
        return false;
      }
    } else if (dk == 1 && di >= -1 && di <= 1 && dj >= -1 && dj <= 1) {
      out.family = kInPlane + 3 * (dj + 1) + (di + 1);
    } else {
      return false;
    }
    return true;
  };
  const auto slots = [](const LatticeBody& g) {
    return static_cast<std::size_t>(g.plane) * g.planes;
  };
  if (!place_springs<kFamilies>(active, bodies_, place, slots)) {
    clear();
    return false;
  }
  // The families with springs (the plane buffers come with the blocks, make_blocks).
  for (LatticeBody& g : bodies_) {
    for (int f = 0; f < kFamilies; ++f) {
      if (!g.family[f].none) g.present[g.present_count++] = f;
    }
  }
  return true;
}

void LatticeKernel::size_buffers(const LatticeBody& g, Buffers& buf) const {
  // Reads reach nx1 + 1 entries before and after a plane (the offsets), and spring rows run in
  // whole vectors past its end: pad by whole vectors.
  buf.pad = whole_lanes(g.nx1 + 1);
  const std::size_t span = static_cast<std::size_t>(whole_lanes(g.plane) + 2 * buf.pad);
  // x slots, accel (3 entries a node), sums; then the floats.
  const std::size_t doubles = (9 + 3 + 3) * span;
  const std::size_t floats = (9 + 3 * (kInPlane + 2 * kAcross)) * span;
  buf.arena.assign(doubles + (floats + 1) / 2, 0.0);
  double* next_d = buf.arena.data();
  float* next_f = reinterpret_cast<float*>(buf.arena.data() + doubles);
  const auto carve_d = [&](Span<double>& s) {
    s.p = next_d + buf.pad;
    s.n = g.plane;
    next_d += span;
  };
  const auto carve_f = [&](Span<float>& s) {
    s.p = next_f + buf.pad;
    s.n = g.plane;
    next_f += span;
  };
  for (auto& slot : buf.x)
    for (auto& c : slot) carve_d(c);
  buf.accel.p = next_d;
  buf.accel.n = 3 * g.plane;
  next_d += 3 * span;
  for (auto& c : buf.sum) carve_d(c);
  for (auto& slot : buf.w)
    for (auto& c : slot) carve_f(c);
  for (auto& f : buf.in)
    for (auto& c : f) carve_f(c);
  for (auto& f : buf.cur)
    for (auto& c : f) carve_f(c);
  for (auto& f : buf.prev)
    for (auto& c : f) carve_f(c);
}

void LatticeKernel::make_blocks(int threads) {
  std::vector<int> planes(bodies_.size());
  for (std::size_t b = 0; b < bodies_.size(); ++b) planes[b] = bodies_[b].planes;
  sweeper_.make_blocks(threads, planes);
  const std::vector<Block>& blocks = sweeper_.blocks();
  buffers_.resize(blocks.size());
  for (std::size_t i = 0; i < blocks.size(); ++i) {
    size_buffers(bodies_[blocks[i].body], buffers_[i]);
  }
}

std::size_t LatticeKernel::bytes() const {
  std::size_t n = 0;
  for (const LatticeBody& g : bodies_) {
    for (const FamilyParams& p : g.family) n += p.bytes();
  }
  for (const Buffers& buf : buffers_) n += buf.arena.size() * sizeof(double);
  return n;
}

void LatticeKernel::load_plane(const KernelTable& kernels, const LatticeBody& g, int k,
                               const double* x, const double* xp, bool damping, Buffers& buf,
                               int slot) const {
  const int P = g.plane;
  load_nodes(kernels, P, x + 3 * (g.first_node + k * P), xp + 3 * (g.first_node + k * P), damping,
             buf, slot);
}

void LatticeKernel::prepare(const Block& blk, const StepConstants& c, Buffers& buf,
                            const double* x, const double* xp) const {
  const LatticeBody& g = bodies_[blk.body];
  const int P = g.plane;
  load_plane(*c.kernels, g, blk.begin, x, xp, c.damping, buf, 0);
  if (blk.begin > 0) {
    // The springs from the plane below, as the sweep of a block below computes them.
    const int k = blk.begin - 1;
    load_plane(*c.kernels, g, k, x, xp, c.damping, buf, 1);
    for (int q = 0; q < g.present_count; ++q) {
      const int f = g.present[q];
      if (f < kInPlane) continue;
      const FamilyParams& p = g.family[f];
      const auto& out = buf.prev[f - kInPlane];
      family_row(*c.kernels, c.damping, P, buf, 1, 0, 0, g.offset[f], p, k * P, c.inv_dt, out, 0);
    }
  } else {
    const int lanes = whole_lanes(P);
    for (int f = 0; f < kAcross; ++f) {
      for (auto& s : buf.prev[f]) std::fill(s.p, s.p + lanes, 0.0f);  // no plane below plane 0
    }
  }
  if (blk.end < g.planes) load_plane(*c.kernels, g, blk.end, x, xp, c.damping, buf, 2);
}

int LatticeKernel::sweep(const Model& model, const StepConstants& c, const Block& blk,
                         Buffers& buf, double* x, double* xp, double* v, const BlockFlags* below,
                         const BlockFlags* above, std::uint64_t step) const {
  const LatticeBody& g = bodies_[blk.body];
  const int P = g.plane;
  const int lanes = whole_lanes(P);
  int finite = 1;
  int cur = 0;  // prepare put plane begin there
  for (int k = blk.begin; k < blk.end; ++k) {
    const bool up = k + 1 < g.planes;
    int next = -1;
    if (up) {
      if (k + 1 == blk.end) {
        next = 2;  // the next block's first plane, read by prepare
      } else {
        next = cur == 0 ? 1 : 0;
        load_plane(*c.kernels, g, k + 1, x, xp, c.damping, buf, next);
      }
    }
    // Springs within plane k and from plane k to k + 1 (none above the last plane). A spring
    // row runs in whole vectors past the plane's end, with the next plane's parameters there.
    // The gather reads an across family of offset d < 0 up to -d entries past the end: slots
    // s' < -d of the next plane, on its face j = 0 (or at i = 0 of row 1), from which no spring
    // of that family leaves the block. Their parameters are empty: zero force.
    for (int q = 0; q < g.present_count; ++q) {
      const int f = g.present[q];
      const FamilyParams& p = g.family[f];
      if (f < kInPlane) {
        family_row(*c.kernels, c.damping, P, buf, cur, 0, cur, g.offset[f], p, k * P, c.inv_dt,
                   buf.in[f], 0);
        continue;
      }
      const auto& out = buf.cur[f - kInPlane];
      if (!up) {
        for (const auto& s : out) std::fill(s.p, s.p + lanes, 0.0f);
        continue;
      }
      family_row(*c.kernels, c.damping, P, buf, cur, 0, next, g.offset[f], p, k * P, c.inv_dt, out,
                 0);
    }
    // Gather, family by family in a fixed order: node n of plane k is end j of spring n - o of
    // an in-plane family and of spring n - d of an across family from plane k - 1 (sign +), and
    // end i of spring n of either (sign -). Then dt^2 a per degree of freedom, node by node
    // (x, y, z) as the state is, and Eq. 11 over the plane's 3 P degrees of freedom.
    // The sums in double: both ends of a spring get the same float force, and a double sum of
    // them keeps the total force on the body zero to double rounding (momentum, FreeCube tests).
    for (int comp = 0; comp < 3; ++comp) {
      double* __restrict sum = buf.sum[comp].p;
      std::fill(sum, sum + P, 0.0);
      for (int q = 0; q < g.present_count; ++q) {
        const int f = g.present[q];
        const int o = g.offset[f];
        const float* __restrict to_i =
            f < kInPlane ? buf.in[f][comp].p : buf.cur[f - kInPlane][comp].p;
        const float* __restrict to_j =
            (f < kInPlane ? buf.in[f][comp].p : buf.prev[f - kInPlane][comp].p) - o;
        c.kernels->add_difference(P, to_j, to_i, sum);
      }
    }
    const int n0 = g.first_node + k * P;
    double* accel = buf.accel.p;
    const double* const forces[3] = {buf.sum[0].p, buf.sum[1].p, buf.sum[2].p};
    c.kernels->lattice_accel(P, forces, g.uniform_mass ? nullptr : model.inv_mass.data() + n0,
                             g.inv_mass_all, c.dt2, c.g, accel);
    double* px = x + 3 * n0;
    double* pp = xp + 3 * n0;
    // Plane k is about to be overwritten: the neighbour that reads it (the block below reads
    // this block's first plane, the block above its last) must have read it.
    if (k == blk.begin && below != nullptr) wait_for(&below->prepared, step);
    if (k == blk.end - 1 && above != nullptr) wait_for(&above->prepared, step);
    finite &=
        central_difference_update(c, 3 * P, accel, px, pp, v != nullptr ? v + 3 * n0 : nullptr);
    // Plane k's springs to k + 1 are plane k + 1's from below.
    for (int f = 0; f < kAcross; ++f) std::swap(buf.prev[f], buf.cur[f]);
    cur = next;
  }
  return finite;
}

int LatticeKernel::step_n(const Model& model, const StepParams& params, Matrix3Xd& x,
                          Matrix3Xd& x_prev, Matrix3Xd& v, int steps,
                          const GridKernel::Prescribe& prescribe) {
  return step_n(model, params, x.data(), x_prev.data(), v.data(), steps, prescribe);
}

int LatticeKernel::step_n(const Model& model, const StepParams& params, double* x,
                          double* x_prev, double* v, int steps,
                          const GridKernel::Prescribe& prescribe) {
  const int threads = std::max(1, std::min(params.threads, kMaxThreads));
  // World prepares on a thread change.
  if (threads != sweeper_.blocks_threads()) make_blocks(threads);
  const StepConstants c(params);
  const std::vector<Block>& blocks = sweeper_.blocks();
  // Block b reads the plane below its first and the plane above its last (prepare), and
  // overwrites its first and last planes once the neighbour reading them has read them.
  auto prepare_b = [&](int b) { prepare(blocks[b], c, buffers_[b], x, x_prev); };
  auto sweep_b = [&](int b, bool last, const BlockFlags* below, const BlockFlags* above,
                     std::uint64_t step) {
    return sweep(model, c, blocks[b], buffers_[b], x, x_prev, last ? v : nullptr, below, above,
                 step) != 0;
  };
  auto prescribe_block = [&](int b) {
    if (!prescribe.fn) return;
    const LatticeBody& g = bodies_[blocks[b].body];
    prescribe.fn(prescribe.context, g.first_node + blocks[b].begin * g.plane,
                 g.first_node + blocks[b].end * g.plane);
  };
  auto prescribe_all = [&] {
    if (prescribe.fn) prescribe.fn(prescribe.context, 0, model.node_count());
  };
  const auto batch = [&](bool team, int n) {
    return sweeper_.run_batch(team, n, prepare_b, sweep_b, prescribe_block, prescribe_all);
  };
  // With a team, ThreadChoice times every batch and picks the team or this thread alone.
  return sweeper_.step_n(steps, threads, batch);
}

}  // namespace mass_spring_sim
