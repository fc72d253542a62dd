// Internal spring forces, paper Eqs. 1-2. Plain loops over flat arrays; no allocation.
#pragma once

#include <Eigen/Core>

#include "mass_spring_sim/core/model.h"

namespace mass_spring_sim {

// Below this current length [m] a spring has no direction: it contributes no force
// (instead of dividing by ~0 and producing NaN).
constexpr double kMinSpringLength = 1e-12;

// f += sum over springs of the force on each node, with r = x_i - x_j, l = |r|, e = r/l:
//   f_j += [k (l - l0) + d ((v_i - v_j) . e)] e,   f_i -= the same      (Eqs. 1 and 2)
// The damping velocity is the lagged one, v = (x - x_prev) / dt (see central_difference.h).
// `x_prev` and `inv_dt` are ignored when `with_damping` is false (no damping pass).
// Shapes: x, x_prev, f are 3 x N.
void add_spring_forces(const Springs& springs, const Eigen::Matrix3Xd& x,
                       const Eigen::Matrix3Xd& x_prev, double inv_dt, bool with_damping,
                       Eigen::Matrix3Xd& f);

// The same with the nodes' velocities given directly [m/s], 3 x N (for the velocity-based
// integrators of the ladder: symplectic Euler, velocity Verlet, RK4, implicit Euler).
void add_spring_forces_at_velocity(const Springs& springs, const Eigen::Matrix3Xd& x,
                                   const Eigen::Matrix3Xd& v, bool with_damping,
                                   Eigen::Matrix3Xd& f);

// Elastic energy sum 1/2 k (l - l0)^2 [J] and the largest strain |l - l0| / l0 (springs with
// l0 = 0 are left out of the strain).
void spring_energy_and_strain(const Springs& springs, const Eigen::Matrix3Xd& x,
                              double* elastic_energy_j, double* max_strain);

}  // namespace mass_spring_sim
