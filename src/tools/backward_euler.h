// A fully converged backward-Euler step, by Newton's method with a sparse direct solve: the
// oracle that the iterative implicit rungs (vbd, projective_dynamics) are measured against
// (test_vbd.cpp, bench/vbd_convergence.cpp). Slow and exact; not an integrator of the ladder.
//
// The step solves grad G(x) = 0 with, as in src/core/integrators/vertex_block_descent.cpp,
//   G(x) = sum_i m_i/(2h^2) |x_i - y_i|^2 + c m_i/(2h) |x_i - u_i|^2 + E(x) + D(x),
// y = u + h v + h^2 g: backward Euler with C = cM and the springs' Eqs. 1-2 at the velocity
// (x - u)/h. Pinned and grabbed nodes are at their targets, cut ones stay at u.
#pragma once

#include <Eigen/Core>

#include "mass_spring_sim/core/world.h"

namespace mass_spring_sim {
namespace tools {

struct BackwardEulerStep {
  Matrix3Xd x;            // u_{t+h} [m], 3 x N
  int newton_iterations = 0;
  double residual_n = 0.0;       // largest |grad G| on a free node at x [N]
  // Largest node displacement of the last Newton correction [m]: past the first iterations the
  // convergence is at least linear with a small factor, so the error of x is below this.
  double last_correction_m = 0.0;
  bool converged = false;
};

// -grad G at x on every free node (0 on prescribed ones), 3 x N [N].
Matrix3Xd backward_euler_residual(const World& world, double h_s,
                                         const Matrix3Xd& x);

// One step of h_s from the world's state (not changed), Newton iterations until the largest
// residual is below tolerance_n or the correction below 1e-14 m (at most 100 iterations).
BackwardEulerStep backward_euler_step(const World& world, double h_s, double tolerance_n = 1e-10);

}  // namespace tools
}  // namespace mass_spring_sim
