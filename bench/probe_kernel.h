// The limit probe: the same cloth physics as World::step (spring forces of Eqs. 1-2 with the
// lagged damping velocity, then the central-difference update of Eq. 11 with c = 0), written as
// lean as this machine allows, to say what fraction of the hardware our step reaches.
//
// What makes it lean (each one is a change the core could make, see docs/benchmarks.md):
// - Structure of arrays: x, y, z in separate contiguous arrays (T = float or double), so a row
//   of nodes is a unit-stride vector load.
// - No index arrays and no scatter: the regular grid gives the two ends of every spring by
//   offset. Springs are processed by direction family (horizontal, vertical, diagonal,
//   anti-diagonal), row by row, into small row buffers of spring forces (in L1); the force on a
//   node is then a *gather* of the eight buffers around it (fixed signs), so no two lanes ever
//   write the same node, and every loop vectorises.
// - Fused: the spring rows of row r and the update of row r happen in one sweep, while the
//   node data are still in cache.
// - Three rotating position buffers (u_{t-dt}, u_t, u_{t+dt}): a step reads two and writes one
//   (in-place needs two writes), and row blocks on different threads never race.
// - Positions stored as reference + displacement, x = x0 + u: in float, absolute positions near
//   1 m have an ulp (6e-8 m) above the step's increment dt^2 g (2.5e-8 m at dt = 5e-5 s), and the
//   cloth would not move; displacements keep those bits (accuracy: see the checks in
//   bench_step.cpp and docs/benchmarks.md).
// - What the core does not read, the probe does not either: one stiffness and one damping for
//   every spring (the cloth's; the core keeps them so for the builder's uniform families), one
//   node mass, and spring rows in whole vectors (spring_row.h). The rest lengths are read per
//   spring, as the core reads its rest-length offsets, so the probe solves the same problem as
//   the core, not an easier one. (Until session 12 the probe read k, d, l0 and 1/m per spring
//   and node and ran scalar remainder loops, and our step had become faster than it.)
// It does not compute the reported velocity v (the core does, 3 x N more writes per step).
//
// Grid: rows x cols nodes, node (r, c) = r * cols + c; families stored row-major at the index
// of their first node (r, c): H (r,c)-(r,c+1), V (r,c)-(r+1,c), D (r,c)-(r+1,c+1),
// A (r,c+1)-(r+1,c). Spring convention as forces.h: d = x_i - x_j, F = m d / l on j, -F on i.
#pragma once

#include <memory>

namespace mass_spring_sim {
namespace bench {

enum class ProbePrecision { kFloat, kDouble };

class Probe {
 public:
  virtual ~Probe() = default;
  // One step on the calling thread.
  virtual void step() = 0;
  // One step split into two row blocks (this thread and one persistent worker, spin barrier).
  // Bitwise identical to step(): each node's force is summed in the same order on any thread.
  virtual void step_two_threads() = 0;
  // Joins that worker; the next step_two_threads() starts it again. The worker spins while it
  // lives (a lean barrier), so a benchmark must stop it when it is done: left running, it took
  // a core from every benchmark after it.
  virtual void stop_two_threads() = 0;
  // Position of node i at the current time u_t, component c [m].
  virtual double position(int i, int c) const = 0;
  virtual int node_count() const = 0;
  virtual long spring_count() const = 0;
};

// The cloth of bench_scenes.h on a rows x cols grid: equal node masses, rest length = initial
// distance, corners (0, 0) and (0, cols-1) pinned. `u0` and `u_prev` are 3 x N column-major
// (x0 y0 z0 x1 ...) as in our State, so the probe starts from exactly the World's state.
std::unique_ptr<Probe> make_grid_probe(ProbePrecision precision, int rows, int cols,
                                       double node_mass_kg, double k_n_per_m,
                                       double d_n_s_per_m, double gravity_z, double dt_s,
                                       const double* u0, const double* u_prev);

}  // namespace bench
}  // namespace mass_spring_sim
