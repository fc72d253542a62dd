// What the central-difference fast paths share (grid_kernel.h, lattice_kernel.h): a family of
// springs whose ends lie at a fixed offset on a regular grid of nodes, its parameters stored
// per slot (the index of a spring's first node); the vectorised loop that computes a row of
// them from node rows stored as structure of arrays; the two passes of a build over the
// springs; the node-row load and the update of Eq. 11. Internal to the core's fast paths.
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

// n values of a fast path's buffer arena (row or plane buffers), not owned.
template <typename T>
struct Span {
  T* p = nullptr;
  int n = 0;
  T* data() const { return p; }
  T* begin() const { return p; }
  T* end() const { return p + n; }
};

// kMinSpringLength^2 in float: below it a spring has no direction and gives no force.
constexpr float kMinLength2 = static_cast<float>(kMinSpringLength * kMinSpringLength);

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

// One row of springs s = 0..n-1 of a family: end i of spring s is entry s of the row buffers
// (xi, wi), end j entry s of (xj, wj) (the caller offsets the pointers). Eqs. 1-2 with the
// lagged velocity (x - x_prev) / dt, as forces.h: r = x_i - x_j, l = |r|,
//   F = [k (l - l0) + d ((v_i - v_j) . e)] e,   e = r / l,   the force on j [N].
// Precision: r = x_i - x_j and |r|^2 - l0^2 are formed in double (no cancellation however far
// the body has moved, however small the strain), then the stretch is
//   l - l0 = (|r|^2 - l0^2) / (l + l0)
// with l = sqrt(|r|^2) in float: the stretch, hence the elastic force, keeps a relative error of
// ~1e-7 of itself (not of l, which would be k l 6e-8 of noise at rest). Direction, damping and
// the sums are float.
// Rest lengths come as l0[s] (kOffsetL0 false) or as l0_base + l0_offset[s] (true), which is
// the same double (build()).
template <bool kDamping, bool kUniform, bool kOffsetL0>
void spring_row(int n, const double* __restrict xi0, const double* __restrict xi1,
                const double* __restrict xi2, const double* __restrict xj0,
                const double* __restrict xj1, const double* __restrict xj2,
                const float* __restrict wi0, const float* __restrict wi1,
                const float* __restrict wi2, const float* __restrict wj0,
                const float* __restrict wj1, const float* __restrict wj2,
                const float* __restrict k, const float* __restrict d, float k_all, float d_all,
                const double* __restrict l0, const float* __restrict l0_offset,
                double l0_base, double l0_present, float inv_dt, float* __restrict f0,
                float* __restrict f1, float* __restrict f2) {
  for (int s = 0; s < n; ++s) {
    const double rxd = xi0[s] - xj0[s];
    const double ryd = xi1[s] - xj1[s];
    const double rzd = xi2[s] - xj2[s];
    const double l2d = rxd * rxd + ryd * ryd + rzd * rzd;
    const double rest = kOffsetL0 ? l0_base + static_cast<double>(l0_offset[s]) : l0[s];  // m
    const float stretch2 = static_cast<float>(l2d - rest * rest);  // l^2 - l0^2 [m^2]
    const float rx = static_cast<float>(rxd);
    const float ry = static_cast<float>(ryd);
    const float rz = static_cast<float>(rzd);
    const float l2 = static_cast<float>(l2d);
    // No direction below kMinSpringLength: no force. A 0/1 factor and a max, not a branch, so
    // that the loop stays branch-free and vectorises.
    // A family of one stiffness and damping (kUniform) marks a slot without a spring by a
    // rest length at most l0_present (Params).
    const float has_direction =
        l2 >= kMinLength2 && (!kUniform || rest > l0_present) ? 1.0f : 0.0f;
    const float l = std::sqrt(std::max(l2, kMinLength2));
    const float sum = l + static_cast<float>(rest);  // l + l0 > 0: l >= kMinSpringLength
    // One division for both 1 / l and 1 / (l + l0): q = 1 / (l (l + l0)). A square root and a
    // division per spring is what the divider takes per 16 lanes; a second division cost a
    // quarter of the loop.
    const float q = 1.0f / (l * sum);
    const float inv_l = sum * q;
    // Eq. 1: k (l - l0) = k (l^2 - l0^2) / (l + l0), positive in tension.
    float magnitude = (kUniform ? k_all : k[s]) * (stretch2 * (l * q));
    if (kDamping) {  // Eq. 2: d ((v_i - v_j) . e), v = (x - x_prev) / dt
      const float vx = wi0[s] - wj0[s];
      const float vy = wi1[s] - wj1[s];
      const float vz = wi2[s] - wj2[s];
      magnitude += (kUniform ? d_all : d[s]) * inv_dt * (vx * rx + vy * ry + vz * rz) * inv_l;
    }
    const float scale = has_direction * magnitude * inv_l;
    f0[s] = scale * rx;
    f1[s] = scale * ry;
    f2[s] = scale * rz;
  }
}

// A family's spring row from node-row buffers (buf.x[slot][component], buf.w[slot][component],
// spans with data()): end i of spring s at entry s + ci of slot a, end j at entry s + cj of slot
// b, parameters from slot param_offset + s, the force on j to entry s + shift of out[component];
// spring_row's template chosen by how p stores its parameters. Runs n rounded up to whole
// vectors (kLanes). A family without springs (p.none) fills out with zeros.
template <bool kDamping, typename Buffers, typename Span>
void family_row(int n, const Buffers& buf, int a, int ci, int b, int cj, const FamilyParams& p,
                int param_offset, float inv_dt, Span* out, int shift) {
  const auto row = [&](auto uniform, auto offset_l0) {
    spring_row<kDamping, decltype(uniform)::value, decltype(offset_l0)::value>(
        whole_lanes(n), buf.x[a][0].data() + ci, buf.x[a][1].data() + ci,
        buf.x[a][2].data() + ci, buf.x[b][0].data() + cj, buf.x[b][1].data() + cj,
        buf.x[b][2].data() + cj, buf.w[a][0].data() + ci, buf.w[a][1].data() + ci,
        buf.w[a][2].data() + ci, buf.w[b][0].data() + cj, buf.w[b][1].data() + cj,
        buf.w[b][2].data() + cj, p.k.data() + (p.uniform ? 0 : param_offset),
        p.d.data() + (p.uniform ? 0 : param_offset), p.k_all, p.d_all,
        p.l0.data() + (p.l0.empty() ? 0 : param_offset),
        p.l0_offset.data() + (p.l0_offset.empty() ? 0 : param_offset), p.l0_base, p.l0_present,
        inv_dt, out[0].data() + shift, out[1].data() + shift, out[2].data() + shift);
  };
  const bool offset = p.l0.empty();
  if (p.none) {
    for (int c = 0; c < 3; ++c) std::fill(out[c].begin(), out[c].end(), 0.0f);
  } else if (p.uniform && offset) {
    row(std::true_type{}, std::true_type{});
  } else if (p.uniform) {
    row(std::true_type{}, std::false_type{});
  } else if (offset) {
    row(std::false_type{}, std::true_type{});
  } else {
    row(std::false_type{}, std::false_type{});
  }
}

// The constants of one step of Eq. 11, from StepParams: dt^2 [s^2], 1 - c dt/2, 1 / (1 + c dt/2),
// 1 / (2 dt) [1/s], g [m/s^2], 1 / dt in float [1/s] (the springs' lagged velocity) and whether
// springs are damped.
struct StepConstants {
  double dt2 = 0.0, prev_factor = 1.0, inv_denominator = 1.0, half_inv_dt = 0.0;
  double g[3] = {0.0, 0.0, 0.0};
  float inv_dt = 0.0f;
  bool damping = false;
  explicit StepConstants(const StepParams& params) {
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
void load_nodes(int n, const double* __restrict px, const double* __restrict pp, bool damping,
                Buffers& buf, int slot) {
  double* __restrict X = buf.x[slot][0].data();
  double* __restrict Y = buf.x[slot][1].data();
  double* __restrict Z = buf.x[slot][2].data();
  for (int c = 0; c < n; ++c) {
    X[c] = px[3 * c];
    Y[c] = px[3 * c + 1];
    Z[c] = px[3 * c + 2];
  }
  if (!damping) return;
  float* __restrict WX = buf.w[slot][0].data();
  float* __restrict WY = buf.w[slot][1].data();
  float* __restrict WZ = buf.w[slot][2].data();
  for (int c = 0; c < n; ++c) {
    WX[c] = static_cast<float>(px[3 * c] - pp[3 * c]);
    WY[c] = static_cast<float>(px[3 * c + 1] - pp[3 * c + 1]);
    WZ[c] = static_cast<float>(px[3 * c + 2] - pp[3 * c + 2]);
  }
}

// Eq. 11 over n degrees of freedom, with accel[e] = dt^2 (g + f / m) [m]:
//   u_{t+dt} = [dt^2 (g + f / m) + 2 u_t - (1 - c dt/2) u_{t-dt}] / (1 + c dt/2),
// then x_prev <- u_t, x <- u_{t+dt} and, with kWriteV, v_{t+dt} = (3 u_{t+dt} - 4 u_t +
// u_{t-dt}) / (2 dt) (prev_factor = 1 - c dt/2, inv_denominator = 1 / (1 + c dt/2),
// half_inv_dt = 1 / (2 dt)). One flat, unit-stride loop. Returns 0 if some u_{t+dt} is not
// finite, else 1.
template <bool kWriteV>
int central_difference_update(int n, const double* __restrict accel, double* __restrict px,
                              double* __restrict pp, double* __restrict pv, double prev_factor,
                              double inv_denominator, double half_inv_dt) {
  int finite = 1;
  for (int e = 0; e < n; ++e) {
    const double x_now = px[e];
    const double x_old = pp[e];
    const double x_new = (accel[e] + 2.0 * x_now - prev_factor * x_old) * inv_denominator;
    if constexpr (kWriteV) pv[e] = (3.0 * x_new - 4.0 * x_now + x_old) * half_inv_dt;
    pp[e] = x_now;
    px[e] = x_new;
    // |x| <= max is false for NaN and infinity: an AND reduction that vectorises.
    finite &= std::fabs(x_new) <= 1e300;
  }
  return finite;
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
  return true;
}

}  // namespace detail
}  // namespace mass_spring_sim
