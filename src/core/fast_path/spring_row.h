// What the central-difference fast paths share (grid_kernel.h, lattice_kernel.h): a family of
// springs whose ends lie at a fixed offset on a regular grid of nodes, its parameters stored
// per slot (the index of a spring's first node); the call that computes a row of them from node
// rows stored as structure of arrays; the two passes of a build over the springs; the node-row
// load and the update of Eq. 11. The loops themselves are the kernels of the level in use
// (kernels.h, isa.h). Internal to the core's fast paths.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <type_traits>
#include <vector>

#include "mass_spring_sim/core/forces.h"
#include "mass_spring_sim/core/integrator.h"
#include "fast_path/kernels.h"
#include "mass_spring_sim/core/model.h"

namespace mass_spring_sim {

// A family's parameters, one slot per node of the grid (a slot without a spring gives no force).
struct FamilyParams {
  std::vector<float> k, d;  // N/m, N s/m; one per slot, then padding (kLanes)
  // Rest lengths [m] in double, so that l^2 - l0^2 keeps the small strains' bits: either
  // l0, or (l0 empty) l0_base + l0_offset, the same doubles in half the bytes where the
  // offsets are exact as floats (FamilyScan).
  std::vector<double> l0;
  std::vector<float> l0_offset;
  double l0_base = 0.0;
  // Every spring of the family has stiffness k_all [N/m] and damping d_all [N s/m]: then k
  // and d are empty, and a rest length <= l0_present [m] marks a slot without a spring.
  bool uniform = true;
  float k_all = 0.0f, d_all = 0.0f;
  double l0_present = 0.0;
  // The family has no spring (e.g. no shear declared): its forces are zero and nothing is
  // stored or read for it.
  bool none = true;
  // What the kernels read (kernels.h), pointing into the arrays above: set by make_view() once
  // the arrays are final (place_springs); a copy of a FamilyParams needs its own make_view().
  FamilyView view;
  void make_view() {
    view.k = k.empty() ? nullptr : k.data();
    view.d = d.empty() ? nullptr : d.data();
    view.k_all = k_all;
    view.d_all = d_all;
    view.uniform = uniform;
    view.l0 = l0.empty() ? nullptr : l0.data();
    view.l0_offset = l0_offset.empty() ? nullptr : l0_offset.data();
    view.l0_base = l0_base;
    view.l0_present = l0_present;
  }
  std::size_t bytes() const {
    return (k.size() + d.size() + l0_offset.size()) * sizeof(float) + l0.size() * sizeof(double);
  }
};

// Rest lengths as l0_base + l0_offset[s] (a double and a float per slot) when that gives every
// spring's l0 back bit for bit: 4 bytes a spring instead of 8. It does on the builder's cloths
// and cubes, whose rest lengths within a family differ by a few units in the last place (they
// are the initial distances of nodes spaced evenly), so that l0 - l0_base has a few bits and a
// float holds it exactly. Otherwise (rest lengths of any other spread) the family keeps the
// doubles. An empty slot gets a rest length in [0, l0_present]: 0 with the doubles, at most 2^-24
// l0_base with offsets, and every spring of a uniform family must then be longer than
// l0_present = l0_base / 2. What build() learns of a family in its first pass over the springs,
// before it allocates:
struct FamilyScan {
  bool any = false;            // the family has a spring
  float k_all = 0.0f, d_all = 0.0f;
  bool uniform = true;         // every spring has k_all, d_all and l0 > 0
  double base = 0.0;           // the first spring's l0 [m]
  bool offsets_exact = true;   // base + float(l0 - base) == l0 for every spring
  bool above_half = true;      // l0 > base / 2 for every spring

  void add(float k, float d, double l0) {
    if (!any) {
      any = true;
      k_all = k;
      d_all = d;
      base = l0;
    }
    uniform = uniform && k == k_all && d == d_all && l0 > 0.0;
    const float offset = static_cast<float>(l0 - base);
    offsets_exact = offsets_exact && base + static_cast<double>(offset) == l0;
    above_half = above_half && l0 > 0.5 * base;
  }
  // The empty slot's offset: -base rounded toward zero, so that base + empty >= 0.
  float empty_offset() const {
    float empty = -static_cast<float>(base);
    if (-static_cast<double>(empty) > base) empty = std::nextafter(empty, 0.0f);
    return empty;
  }
  bool offsets() const {
    return any && base > 0.0 && offsets_exact && (!uniform || above_half) &&
           base + static_cast<double>(empty_offset()) <= 0.5 * base;
  }
  // Sizes the family's arrays for `slots` slots, every slot empty.
  void allocate(std::size_t slots, FamilyParams& p) const {
    p.none = !any;
    if (p.none) return;
    p.uniform = uniform;
    p.k_all = k_all;
    p.d_all = d_all;
    if (!uniform) {
      p.k.assign(slots, 0.0f);
      p.d.assign(slots, 0.0f);
    }
    if (offsets()) {
      p.l0_base = base;
      p.l0_present = 0.5 * base;
      p.l0_offset.assign(slots, empty_offset());
    } else {
      p.l0.assign(slots, 0.0);
    }
  }
  static void set(FamilyParams& p, int slot, float k, float d, double l0) {
    if (!p.uniform) {
      p.k[slot] = k;
      p.d[slot] = d;
    }
    if (p.l0.empty()) {
      p.l0_offset[slot] = static_cast<float>(l0 - p.l0_base);
    } else {
      p.l0[slot] = l0;
    }
  }
};

namespace detail {

// Spring rows are computed in whole vectors of kLanes floats (AVX-512: 16): a row of 127
// springs left 15 to GCC's scalar remainder loop, which took a fifth of the force time. The
// springs past the end of a row read the padding of the row buffers (zero) and parameters that
// are zero (the empty last-column slots) or belong to the next row, and write entries past
// `cols` of the force rows, which the cloth's gather never reads (the lattice's reads some of
// them, which hold zero: lattice_kernel.cpp says why). Row buffers and parameter arrays carry
// kLanes slots of padding for it.
constexpr int kLanes = 16;
inline int whole_lanes(int n) { return (n + kLanes - 1) / kLanes * kLanes; }
inline int padded(int cols) { return whole_lanes(cols) + kLanes; }

// A family's spring row from node-row buffers (buf.x[slot][component], buf.w[slot][component],
// spans with data()): end i of spring s at entry s + ci of slot a, end j at entry s + cj of slot
// b, parameters from slot param_offset + s, the force on j to entry s + shift of out[component],
// by the kernels of the level in use (kernels.h: SpringRowArgs says what each field is). Runs n
// rounded up to whole vectors (kLanes). A family without springs (p.none) fills out with zeros.
template <typename Buffers, typename Span>
void family_row(const KernelTable& kernels, bool damping, int n, const Buffers& buf, int a,
                int ci, int b, int cj, const FamilyParams& p, int param_offset, float inv_dt,
                Span* out, int shift) {
  if (p.none) {
    for (int c = 0; c < 3; ++c) std::fill(out[c].begin(), out[c].end(), 0.0f);
    return;
  }
  const SpringRowArgs r{buf.x[a], buf.x[b], buf.w[a],     buf.w[b], out,   &p.view,
                        ci,       cj,       param_offset, shift,    inv_dt, damping};
  kernels.spring_row(whole_lanes(n), r);
}

// The constants of one step of Eq. 11, from StepParams: dt^2 [s^2], 1 - c dt/2, 1 / (1 + c dt/2),
// 1 / (2 dt) [1/s], g [m/s^2], 1 / dt in float [1/s] (the springs' lagged velocity), whether
// springs are damped, and the kernels of the level in use (isa.h), taken once per batch.
struct StepConstants {
  double dt2 = 0.0, prev_factor = 1.0, inv_denominator = 1.0, half_inv_dt = 0.0;
  double g[3] = {0.0, 0.0, 0.0};
  float inv_dt = 0.0f;
  bool damping = false;
  const KernelTable* kernels = nullptr;
  explicit StepConstants(const StepParams& params) : kernels(&active_kernels()) {
    const double dt = params.dt_s;
    const double half_c_dt = 0.5 * params.environment_damping_per_s * dt;
    dt2 = dt * dt;
    prev_factor = 1.0 - half_c_dt;
    inv_denominator = 1.0 / (1.0 + half_c_dt);
    half_inv_dt = 0.5 / dt;
    for (int c = 0; c < 3; ++c) g[c] = params.gravity_m_per_s2[c];
    inv_dt = static_cast<float>(1.0 / dt);
    damping = params.spring_damping;
  }
};

// Nodes [0, n) of x and x_prev (x, y, z per node, as the state) into slot `slot` of a fast
// path's node-row buffers, structure of arrays: buf.x[slot][component] the positions [m] and,
// with damping, buf.w[slot][component] the lagged displacement u_t - u_{t-dt} [m] (small, so
// float keeps ~7 digits of it).
template <typename Buffers>
void load_nodes(const KernelTable& kernels, int n, const double* px, const double* pp,
                bool damping, Buffers& buf, int slot) {
  double* const xs[3] = {buf.x[slot][0].data(), buf.x[slot][1].data(), buf.x[slot][2].data()};
  float* const ws[3] = {buf.w[slot][0].data(), buf.w[slot][1].data(), buf.w[slot][2].data()};
  kernels.load_nodes(n, px, pp, damping, xs, ws);
}

// Eq. 11 over n degrees of freedom by the kernels in use (kernels.h, UpdateArgs), with
// accel[e] = dt^2 (g + f / m) [m]: x_prev <- u_t, x <- u_{t+dt}, and v_{t+dt} unless v is null.
// Returns 0 if some u_{t+dt} is not finite, else 1.
inline int central_difference_update(const StepConstants& k, int n, const double* accel,
                                     double* px, double* pp, double* pv) {
  UpdateArgs u;
  u.accel = accel;
  u.x = px;
  u.x_prev = pp;
  u.v = pv;
  u.prev_factor = k.prev_factor;
  u.inv_denominator = k.inv_denominator;
  u.half_inv_dt = k.half_inv_dt;
  return k.kernels->update(n, u);
}

// What a fast path's build() shares: the bodies' 1/m, which body owns each node, and the two
// passes over the active springs.

// Whether every node of `body` has the first one's 1/m, written to *inv_mass_all [1/kg].
inline bool uniform_inverse_mass(const Model& model, const Body& body, double* inv_mass_all) {
  *inv_mass_all = model.inv_mass[body.first_node];
  for (int n = body.first_node; n < body.first_node + body.node_count; ++n) {
    if (model.inv_mass[n] != *inv_mass_all) return false;
  }
  return true;
}

// index_of_body[b] (the fast path's own index of model body b, or -1) for every node.
inline std::vector<int> owner_of_nodes(const Model& model, const std::vector<int>& index_of_body) {
  std::vector<int> owner(model.node_count(), -1);
  for (std::size_t b = 0; b < model.bodies.size(); ++b) {
    const Body& body = model.bodies[b];
    for (int n = body.first_node; n < body.first_node + body.node_count; ++n) {
      owner[n] = index_of_body[b];
    }
  }
  return owner;
}

// Where a fast path keeps a spring: its body, family and slot.
struct SpringPlace {
  int body = -1, family = -1, slot = -1;
};

// The two passes of build() over the active springs, place(s, out) saying where spring s goes
// (false: nowhere on this path). The first checks that every spring has a place, that the
// springs come body by body and that no two share a family's slot, and learns what each family
// needs (FamilyScan); the second allocates only that, slots(body) slots (and kLanes of padding)
// a family, and sets the springs. Returns false, having allocated nothing, if a spring does
// not fit.
template <int kFamilies, typename Body, typename Place, typename Slots>
bool place_springs(const Springs& active, std::vector<Body>& bodies, const Place& place,
                   const Slots& slots) {
  std::size_t most = 0;
  for (const Body& g : bodies) most = std::max<std::size_t>(most, slots(g));
  std::vector<std::uint8_t> taken[kFamilies];
  for (auto& t : taken) t.assign(most, 0);
  std::vector<std::array<FamilyScan, kFamilies>> scan(bodies.size());
  // Slots are marked body by body; `taken` is reset between bodies.
  int current_body = -1;
  for (int s = 0; s < active.size(); ++s) {
    SpringPlace at;
    if (!place(s, at) || at.body < current_body) return false;  // or a body's springs split
    if (at.body != current_body) {
      for (auto& t : taken) std::fill(t.begin(), t.end(), 0);
      current_body = at.body;
    }
    if (taken[at.family][at.slot]) return false;
    taken[at.family][at.slot] = 1;
    scan[at.body][at.family].add(static_cast<float>(active.stiffness[s]),
                                 static_cast<float>(active.damping[s]), active.rest_length[s]);
  }
  for (std::size_t b = 0; b < bodies.size(); ++b) {
    for (int f = 0; f < kFamilies; ++f) {
      scan[b][f].allocate(slots(bodies[b]) + kLanes, bodies[b].family[f]);
    }
  }
  for (int s = 0; s < active.size(); ++s) {
    SpringPlace at;
    place(s, at);
    FamilyScan::set(bodies[at.body].family[at.family], at.slot,
                    static_cast<float>(active.stiffness[s]), static_cast<float>(active.damping[s]),
                    active.rest_length[s]);
  }
  for (Body& g : bodies) {
    for (FamilyParams& p : g.family) p.make_view();
  }
  return true;
}

}  // namespace detail
}  // namespace mass_spring_sim
