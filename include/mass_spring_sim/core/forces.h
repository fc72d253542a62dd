// Internal spring forces, paper Eqs. 1-2. Plain loops over flat arrays; no allocation.
#pragma once

#include <Eigen/Core>
#include <type_traits>
#include <vector>

#include "mass_spring_sim/core/model.h"
#include "mass_spring_sim/core/unaligned.h"

namespace mass_spring_sim {

// Below this current length [m] a spring has no direction: it contributes no force
// (instead of dividing by ~0 and producing NaN).
constexpr double kMinSpringLength = 1e-12;

// f += sum over springs of the force on each node, with r = x_i - x_j, l = |r|, e = r/l:
//   f_j += [k (l - l0) + d ((v_i - v_j) . e)] e,   f_i -= the same      (Eqs. 1 and 2)
// The damping velocity is the lagged one, v = (x - x_prev) / dt (see central_difference.h).
// `x_prev` and `inv_dt` are ignored when `with_damping` is false (no damping pass).
// Shapes: x, x_prev, f are 3 x N.
void add_spring_forces(const Springs& springs, const Matrix3Xd& x,
                       const Matrix3Xd& x_prev, double inv_dt, bool with_damping,
                       Matrix3Xd& f);

// The same with the nodes' velocities given directly [m/s], 3 x N (for the velocity-based
// integrators of the ladder: symplectic Euler, velocity Verlet, RK4, implicit Euler).
void add_spring_forces_at_velocity(const Springs& springs, const Matrix3Xd& x,
                                   const Matrix3Xd& v, bool with_damping,
                                   Matrix3Xd& f);

// Eqs. 1-2 for spring `s` of `springs` alone, at velocities `v` [m/s] (3 x N): the force on its
// j end [N], the i end taking its negative; zero below kMinSpringLength. The arithmetic of the
// loops above, for code that needs one spring's force (the reactions of a group of nodes).
Eigen::Vector3d spring_force_on_j(const Springs& springs, int s, const Matrix3Xd& x,
                                  const Matrix3Xd& v);

// Which springs touch each node, for the gather form of the force pass: the springs of node n
// are entries [offsets[n], offsets[n+1]) of `end` (ascending spring index), each entry 2 s + 1
// where n is spring s's j end (its force counts +F_s) and 2 s where n is its i end (-F_s). The
// sign lives in the index's low bit: 4 bytes per entry instead of an int and a double.
// Built when the springs change, never per step.
struct SpringIncidence {
  std::vector<int> offsets;  // shape N + 1
  std::vector<int> end;      // shape 2 S
  static int spring(int entry) { return entry >> 1; }
  // +1.0 at the j end, -1.0 at the i end.
  static double sign(int entry) { return static_cast<double>(2 * (entry & 1) - 1); }
};
void build_incidence(const Springs& springs, int node_count, SpringIncidence* out);

// Gather form of add_spring_forces, in two passes that need no atomics and give the same sums
// on any number of threads (each node adds its springs in ascending order):
//   1. per spring s: F_s = [k (l - l0) + d ((v_i - v_j) . e)] e, the force on j (Eqs. 1-2);
//   2. per node n: f_n = sum over its springs of sign * F_s.
// `spring_force` is 3 x (at least S); the node pass is left to the caller (the integrator fuses
// it with its update). Lagged velocity as in add_spring_forces. Runs on `threads` threads.
void spring_forces_per_spring(const Springs& springs, const Matrix3Xd& x,
                              const Matrix3Xd& x_prev, double inv_dt, bool with_damping,
                              int threads, Matrix3Xd& spring_force);

// Runs body(chunk, begin, end) over [0, n) split into `threads` contiguous chunks, one per
// thread (OpenMP; a static split, so every run makes the same chunks). At most 64 chunks.
constexpr int kMaxThreads = 64;
void for_each_chunk_impl(int threads, int n, void (*call)(void*, int, int, int), void* context);
template <typename Body>
void for_each_chunk(int threads, int n, Body&& body) {
  using B = std::remove_reference_t<Body>;
  for_each_chunk_impl(
      threads, n,
      [](void* c, int chunk, int begin, int end) { (*static_cast<B*>(c))(chunk, begin, end); },
      &body);
}

// Energies are summed in fixed chunks of kEnergyChunk springs or nodes, then the chunks' sums in
// chunk order. The chunks do not depend on the
// thread count, so a sum whose chunks ran on a team of threads (World's blow-up check, on the
// fast path's threads) has the same bits as one summed by a single thread (diagnostics).
constexpr int kEnergyChunk = 2048;
// Within a chunk, term t goes to partial sum t % kEnergyLanes, the partial sums added in order:
// independent additions instead of one chain, and one vector of doubles on AVX-512.
constexpr int kEnergyLanes = 8;
inline int energy_chunks(int count) { return (count + kEnergyChunk - 1) / kEnergyChunk; }

// Elastic energy sum 1/2 k (l - l0)^2 [J] and the largest strain |l - l0| / l0 (springs with
// l0 = 0 are left out of the strain).
void spring_energy_and_strain(const Springs& springs, const Matrix3Xd& x,
                              double* elastic_energy_j, double* max_strain);

// The elastic energy [J] of springs [chunk kEnergyChunk, (chunk + 1) kEnergyChunk), for the
// blow-up check: the same terms in the same order as spring_energy_and_strain, whose energy
// is the sum of these in chunk order, bit for bit.
double spring_elastic_energy_chunk(const Springs& springs, const Matrix3Xd& x, int chunk);

}  // namespace mass_spring_sim
