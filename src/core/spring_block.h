// One spring's stiffness block, K_s = -df_i/du_i of Eq. 1 (forces.h) at r = x_i - x_j,
// l = |r| >= kMinSpringLength:
//   K_s = k [e e^T + g (I - e e^T)],   e = r / l,   g = 1 - l0 / l,
// g the tension (geometric) term, negative in compression. Clamped at 0 there (clamp), K_s is
// positive semi-definite: implicit Euler's linearisation (integrators/implicit_euler.cpp).
// Unclamped, it is the true Hessian: the stiffness of a configuration (modes.cpp). The critical
// step's bound (stability.cpp) bounds its entries by the same two terms. Internal to the core.
#pragma once

#include <Eigen/Core>
#include <algorithm>

namespace mass_spring_sim {

inline Eigen::Matrix3d spring_stiffness_block(double k, double l0, const Eigen::Vector3d& r,
                                              double l, bool clamp) {
  const Eigen::Vector3d e = r / l;
  const Eigen::Matrix3d ee = e * e.transpose();
  const double g = clamp ? std::max(0.0, 1.0 - l0 / l) : 1.0 - l0 / l;
  return k * (ee + g * (Eigen::Matrix3d::Identity() - ee));
}

}  // namespace mass_spring_sim
