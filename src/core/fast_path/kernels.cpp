// The fast paths' hot loops (kernels.h), compiled once per instruction-set level: MSS_ISA_NS
// names this copy's namespace and the target flags come with it (CMakeLists.txt). Each loop is
// plain, unit-stride and branch-free, so that the compiler vectorises it at every level, and
// each computes its results by the same operations in the same order at every level, so every
// level gives the same bits (isa.h). The fused multiply-adds are written out (mul_add): one
// rounding at every level, the FMA instruction at avx2 and avx512, the C library's exact fma
// at the baseline (slower there: docs/performance.md, "Instruction-set levels"); nothing else is
// contracted (the package builds with -ffp-contract=off). Nothing of std:: or Eigen is used
// here beyond what inlines (kernels.h says why).
#include "fast_path/kernels.h"

#include <cmath>
#include <cstdint>

#include "mass_spring_sim/core/forces.h"

#ifndef MSS_ISA_NS
#error "kernels.cpp is compiled once per level, with MSS_ISA_NS set (CMakeLists.txt)"
#endif

namespace mass_spring_sim {
namespace MSS_ISA_NS {
namespace {

// kMinSpringLength^2 in float: below it a spring has no direction and gives no force.
constexpr float kMinLength2 = static_cast<float>(kMinSpringLength * kMinSpringLength);

inline float max_float(float a, float b) { return a < b ? b : a; }
// a b + c rounded once, at every level: the FMA instruction where the level has it (avx2,
// avx512), a call of the C library's fma, exact too, at the baseline. Where the native build
// contracted a b + c into FMA the cube stepped a quarter faster than with none.
inline float mul_add(float a, float b, float c) { return __builtin_fmaf(a, b, c); }
inline double mul_add(double a, double b, double c) { return __builtin_fma(a, b, c); }

// The entries of p before its first 64-byte boundary (p 8-byte aligned), at most n. The state's
// arrays come from malloc, which puts a large block 16 bytes past a page boundary: a loop from
// there splits every vector load and store across two cache lines (docs/performance.md,
// "Instruction-set levels"). Peeled off, the rest of the loop runs on whole lines of x, and of
// x_prev and v, which lie at the same offset. Element by element the same operations: the same
// bits.
int head_to_line(const void* p, int n, int stride_bytes) {
  const auto at = reinterpret_cast<std::uintptr_t>(p);
  for (int h = 0; h < 8 && h < n; ++h) {
    if ((at + static_cast<std::uintptr_t>(h * stride_bytes)) % 64 == 0) return h;
  }
  return 0;
}

// One row of springs s = 0..n-1 (SpringRowArgs). Eqs. 1-2 with the lagged velocity
// (x - x_prev) / dt, as forces.h: r = x_i - x_j, l = |r|,
//   F = [k (l - l0) + d ((v_i - v_j) . e)] e,   e = r / l,   the force on j [N].
// Precision: r = x_i - x_j and |r|^2 - l0^2 are formed in double (no cancellation however far
// the body has moved, however small the strain), then the stretch is
//   l - l0 = (|r|^2 - l0^2) / (l + l0)
// with l = sqrt(|r|^2) in float: the stretch, hence the elastic force, keeps a relative error of
// ~1e-7 of itself (not of l, which would be k l 6e-8 of noise at rest). Direction, damping and
// the sums are float.
// The pointers are parameters, each __restrict: GCC then knows that no two alias and vectorises
// the loop without run-time overlap checks (with the pointers read from SpringRowArgs into
// locals it did not, and the loop ran scalar at a third of the speed).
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
    const double l2d = mul_add(rzd, rzd, mul_add(ryd, ryd, rxd * rxd));
    const double rest = kOffsetL0 ? l0_base + static_cast<double>(l0_offset[s]) : l0[s];  // m
    const float stretch2 = static_cast<float>(mul_add(-rest, rest, l2d));  // l^2 - l0^2 [m^2]
    const float rx = static_cast<float>(rxd);
    const float ry = static_cast<float>(ryd);
    const float rz = static_cast<float>(rzd);
    const float l2 = static_cast<float>(l2d);
    // No direction below kMinSpringLength: no force. A 0/1 factor and a max, not a branch, so
    // that the loop stays branch-free and vectorises.
    // A family of one stiffness and damping (kUniform) marks a slot without a spring by a
    // rest length at most l0_present (FamilyParams).
    const float has_direction =
        l2 >= kMinLength2 && (!kUniform || rest > l0_present) ? 1.0f : 0.0f;
    const float l = std::sqrt(max_float(l2, kMinLength2));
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
      const float dot = mul_add(vz, rz, mul_add(vy, ry, vx * rx));
      magnitude = mul_add((kUniform ? d_all : d[s]) * inv_dt * dot, inv_l, magnitude);
    }
    const float scale = has_direction * magnitude * inv_l;
    f0[s] = scale * rx;
    f1[s] = scale * ry;
    f2[s] = scale * rz;
  }
}

template <bool kDamping, bool kUniform, bool kOffsetL0>
void spring_row_of(int n, const SpringRowArgs& a) {
  const FamilyView& f = *a.family;
  const int ci = a.ci, cj = a.cj, o = a.param_offset, shift = a.shift;
  spring_row<kDamping, kUniform, kOffsetL0>(
      n, a.xi[0].p + ci, a.xi[1].p + ci, a.xi[2].p + ci, a.xj[0].p + cj, a.xj[1].p + cj,
      a.xj[2].p + cj, a.wi[0].p + ci, a.wi[1].p + ci, a.wi[2].p + ci, a.wj[0].p + cj,
      a.wj[1].p + cj, a.wj[2].p + cj, kUniform ? nullptr : f.k + o, kUniform ? nullptr : f.d + o,
      f.k_all, f.d_all, kOffsetL0 ? nullptr : f.l0 + o, kOffsetL0 ? f.l0_offset + o : nullptr,
      f.l0_base, f.l0_present, a.inv_dt, a.out[0].p + shift, a.out[1].p + shift,
      a.out[2].p + shift);
}

template <bool kDamping>
void spring_row_damped(int n, const SpringRowArgs& a) {
  const bool offset = a.family->l0 == nullptr;
  const bool uniform = a.family->uniform;
  if (uniform && offset) {
    spring_row_of<kDamping, true, true>(n, a);
  } else if (uniform) {
    spring_row_of<kDamping, true, false>(n, a);
  } else if (offset) {
    spring_row_of<kDamping, false, true>(n, a);
  } else {
    spring_row_of<kDamping, false, false>(n, a);
  }
}

void any_spring_row(int n, const SpringRowArgs& a) {
  if (a.damping) {
    spring_row_damped<true>(n, a);
  } else {
    spring_row_damped<false>(n, a);
  }
}

// Structure of arrays from (x, y, z) per node; w = x - x_prev is small, so float keeps ~7
// digits of it.
void load_nodes_from(int n, const double* __restrict px, const double* __restrict pp,
                     bool damping, double* const out_x[3], float* const out_w[3]) {
  double* __restrict X = out_x[0];
  double* __restrict Y = out_x[1];
  double* __restrict Z = out_x[2];
  for (int c = 0; c < n; ++c) {
    X[c] = px[3 * c];
    Y[c] = px[3 * c + 1];
    Z[c] = px[3 * c + 2];
  }
  if (!damping) return;
  float* __restrict WX = out_w[0];
  float* __restrict WY = out_w[1];
  float* __restrict WZ = out_w[2];
  for (int c = 0; c < n; ++c) {
    WX[c] = static_cast<float>(px[3 * c] - pp[3 * c]);
    WY[c] = static_cast<float>(px[3 * c + 1] - pp[3 * c + 1]);
    WZ[c] = static_cast<float>(px[3 * c + 2] - pp[3 * c + 2]);
  }
}

void load_nodes(int n, const double* px, const double* pp, bool damping, double* const out_x[3],
                float* const out_w[3]) {
  const int h = head_to_line(px, n, 3 * sizeof(double));
  load_nodes_from(h, px, pp, damping, out_x, out_w);
  double* const x_rest[3] = {out_x[0] + h, out_x[1] + h, out_x[2] + h};
  float* const w_rest[3] = {damping ? out_w[0] + h : nullptr, damping ? out_w[1] + h : nullptr,
                            damping ? out_w[2] + h : nullptr};
  load_nodes_from(n - h, px + 3 * h, pp + 3 * h, damping, x_rest, w_rest);
}

// Node (r, c) is end j of H(r, c-1), V(r-1, c), D(r-1, c-1), A(r-1, c) (sign +) and end i of
// H(r, c), V(r, c), D(r, c), A(r, c-1) (sign -), entry c + 1 of a padded row being column c;
// then dt^2 (g + f / m) node by node (x, y, z), as the state is stored.
template <bool kUniformMass>
void grid_gather_mass(int cols, const GridGatherArgs& a) {
  const double* __restrict inv_m = a.inv_mass;
  double* __restrict accel = a.accel;
  const double inv_mass_all = a.inv_mass_all, dt2 = a.dt2;
  for (int c = 0; c < cols; ++c) {
    const double m_inv = kUniformMass ? inv_mass_all : inv_m[c];
    for (int comp = 0; comp < 3; ++comp) {
      const float* __restrict H = a.cur[0][comp].p;
      const float* __restrict V = a.cur[1][comp].p;
      const float* __restrict D = a.cur[2][comp].p;
      const float* __restrict A = a.cur[3][comp].p;
      const float* __restrict Vp = a.prev[0][comp].p;
      const float* __restrict Dp = a.prev[1][comp].p;
      const float* __restrict Ap = a.prev[2][comp].p;
      const float f = (H[c] - H[c + 1]) + (Vp[c + 1] - V[c + 1]) + (Dp[c] - D[c + 1]) +
                      (Ap[c + 1] - A[c]);
      accel[3 * c + comp] = dt2 * mul_add(static_cast<double>(f), m_inv, a.g[comp]);
    }
  }
}

void grid_gather(int cols, const GridGatherArgs& a) {
  if (a.inv_mass == nullptr) {
    grid_gather_mass<true>(cols, a);
  } else {
    grid_gather_mass<false>(cols, a);
  }
}

void add_difference(int n, const float* __restrict to_j, const float* __restrict to_i,
                    double* __restrict sum) {
  for (int s = 0; s < n; ++s) sum[s] += static_cast<double>(to_j[s]) - static_cast<double>(to_i[s]);
}

void lattice_accel(int n, const double* const f[3], const double* __restrict inv_m,
                   double inv_mass_all, double dt2, const double g[3], double* __restrict accel) {
  const double* __restrict fx = f[0];
  const double* __restrict fy = f[1];
  const double* __restrict fz = f[2];
  const double gx = g[0], gy = g[1], gz = g[2];
  for (int s = 0; s < n; ++s) {
    const double m_inv = inv_m == nullptr ? inv_mass_all : inv_m[s];
    accel[3 * s] = dt2 * mul_add(fx[s], m_inv, gx);
    accel[3 * s + 1] = dt2 * mul_add(fy[s], m_inv, gy);
    accel[3 * s + 2] = dt2 * mul_add(fz[s], m_inv, gz);
  }
}

// Eq. 11 over n degrees of freedom, with accel[e] = dt^2 (g + f / m) [m]:
//   u_{t+dt} = [dt^2 (g + f / m) + 2 u_t - (1 - c dt/2) u_{t-dt}] / (1 + c dt/2),
// then x_prev <- u_t, x <- u_{t+dt} and, with kWriteV, v_{t+dt} = (3 u_{t+dt} - 4 u_t +
// u_{t-dt}) / (2 dt). Returns 0 if some u_{t+dt} is not finite, else 1.
template <bool kWriteV>
int update_dofs(int n, const double* __restrict accel, double* __restrict px,
                double* __restrict pp, double* __restrict pv, double prev_factor,
                double inv_denominator, double half_inv_dt) {
  int finite = 1;
  for (int e = 0; e < n; ++e) {
    const double x_now = px[e];
    const double x_old = pp[e];
    const double x_new =
        mul_add(-prev_factor, x_old, mul_add(2.0, x_now, accel[e])) * inv_denominator;
    if constexpr (kWriteV) pv[e] = mul_add(3.0, x_new, mul_add(-4.0, x_now, x_old)) * half_inv_dt;
    pp[e] = x_now;
    px[e] = x_new;
    // |x| <= max is false for NaN and infinity: an AND reduction that vectorises.
    finite &= std::fabs(x_new) <= 1e300;
  }
  return finite;
}

template <bool kWriteV>
int update_split(int n, const UpdateArgs& a) {
  const int h = head_to_line(a.x, n, sizeof(double));
  const int head = update_dofs<kWriteV>(h, a.accel, a.x, a.x_prev, a.v, a.prev_factor,
                                        a.inv_denominator, a.half_inv_dt);
  const int rest = update_dofs<kWriteV>(n - h, a.accel + h, a.x + h, a.x_prev + h,
                                        kWriteV ? a.v + h : nullptr, a.prev_factor,
                                        a.inv_denominator, a.half_inv_dt);
  return head & rest;
}

int update(int n, const UpdateArgs& a) {
  return a.v != nullptr ? update_split<true>(n, a) : update_split<false>(n, a);
}

// A family's spring row of the grid sweep from node-row slots a (column offset ci) and b (cj),
// n springs rounded up to whole vectors, the force on j to entry s + 1 of out; zeros without
// springs (spring_row.h, family_row).
void sweep_family(const GridSweepArgs& g, int n, int a, int ci, int b, int cj, int f,
                  int param_offset, detail::Span<float>* out) {
  if (g.family[f] == nullptr) {
    for (int c = 0; c < 3; ++c)
      for (int e = 0; e < out[c].n; ++e) out[c].p[e] = 0.0f;
    return;
  }
  GridRowSpans& buf = *g.buf;
  const SpringRowArgs r{buf.x[a], buf.x[b], buf.w[a],     buf.w[b], out,     g.family[f],
                        ci,       cj,       param_offset, 1,        g.inv_dt, g.damping};
  constexpr int kVector = 16;  // spring_row.h, kLanes
  any_spring_row((n + kVector - 1) / kVector * kVector, r);
}

void sweep_load(const GridSweepArgs& g, int r, int slot) {
  GridRowSpans& buf = *g.buf;
  double* const xs[3] = {buf.x[slot][0].p, buf.x[slot][1].p, buf.x[slot][2].p};
  float* const ws[3] = {buf.w[slot][0].p, buf.w[slot][1].p, buf.w[slot][2].p};
  load_nodes(g.cols, g.x + 3 * r * g.cols, g.x_prev + 3 * r * g.cols, g.damping, xs, ws);
}

int grid_sweep(const GridSweepArgs& g, int* cur_slot) {
  GridRowSpans& buf = *g.buf;
  const int C = g.cols;
  int cur = *cur_slot, finite = 1;
  for (int r = g.row_begin; r < g.row_end; ++r) {
    int next = -1;
    if (r + 1 < g.rows) {
      if (r + 1 == g.block_end) {
        next = g.tail_slot;
      } else {
        next = cur == 0 ? 1 : 0;
        sweep_load(g, r + 1, next);
      }
    }
    const int rs = r * C;
    // H (r, c)-(r, c+1); V (r, c)-(r+1, c); D (r, c)-(r+1, c+1); A (r, c+1)-(r+1, c) at (r, c).
    sweep_family(g, C - 1, cur, 0, cur, 1, 0, rs, buf.cur[0]);
    if (r + 1 >= g.rows) {
      for (int f = 1; f < 4; ++f)
        for (int c = 0; c < 3; ++c)
          for (int e = 0; e < buf.cur[f][c].n; ++e) buf.cur[f][c].p[e] = 0.0f;
    } else {
      sweep_family(g, C, cur, 0, next, 0, 1, rs, buf.cur[1]);
      sweep_family(g, C - 1, cur, 0, next, 1, 2, rs, buf.cur[2]);
      sweep_family(g, C - 1, cur, 1, next, 0, 3, rs, buf.cur[3]);
    }
    if (g.wait != nullptr && r == g.block_begin) g.wait(g.wait_context, 0);
    if (g.wait != nullptr && r == g.block_end - 1) g.wait(g.wait_context, 1);
    GridGatherArgs gather;
    gather.cur = buf.cur;
    gather.prev = buf.prev;
    for (int comp = 0; comp < 3; ++comp) gather.g[comp] = g.g[comp];
    gather.inv_mass = g.inv_mass != nullptr ? g.inv_mass + rs : nullptr;
    gather.inv_mass_all = g.inv_mass_all;
    gather.dt2 = g.dt2;
    // accel at the row's x's offset within a line (update peels x to a line boundary).
    double* const px = g.x + 3 * rs;
    gather.accel = buf.accel.p + (reinterpret_cast<std::uintptr_t>(px) % 64) / sizeof(double);
    grid_gather(C, gather);
    UpdateArgs u;
    u.accel = gather.accel;
    u.x = px;
    u.x_prev = g.x_prev + 3 * rs;
    u.v = g.v != nullptr ? g.v + 3 * rs : nullptr;
    u.prev_factor = g.prev_factor;
    u.inv_denominator = g.inv_denominator;
    u.half_inv_dt = g.half_inv_dt;
    finite &= update(3 * C, u);
    for (int f = 0; f < 3; ++f) {
      for (int c = 0; c < 3; ++c) {
        const detail::Span<float> t = buf.prev[f][c];
        buf.prev[f][c] = buf.cur[f + 1][c];
        buf.cur[f + 1][c] = t;
      }
    }
    cur = next;
  }
  *cur_slot = cur;
  return finite;
}

}  // namespace

extern const KernelTable kTable;
const KernelTable kTable = {any_spring_row, load_nodes, add_difference,
                            lattice_accel,  update,     grid_sweep};

}  // namespace MSS_ISA_NS
}  // namespace mass_spring_sim
