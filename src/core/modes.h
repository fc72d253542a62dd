// The lowest elastic vibration mode of one body, at build time: what a scene's `damping_ratio`
// is matched to (builders.cpp, apply_damping_ratio).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "mass_spring_sim/core/model.h"

namespace mass_spring_sim {

struct LowestMode {
  bool ok = false;
  std::string error;               // why there is none (ok == false)
  double omega_rad_per_s = 0.0;    // omega_1 = sqrt(lambda_1) of K phi = lambda M phi
  int rigid_modes = 0;             // zero-stiffness rigid motions left free by the pins (0..6)
  int iterations = 0;              // subspace iterations taken
};

// omega_1 of body b: the smallest non-zero eigenvalue of K phi = lambda M phi over the body's
// free (not pinned) nodes, with K the spring stiffness linearised at the initial positions
// (K_s = k e e^T + k (1 - l0/l)(I - e e^T) per spring, the same blocks as stability.cpp) and M
// the lumped masses. Rigid motions that the pins leave free have lambda = 0 and are deflated
// (removed M-orthogonally from every iterate); any other zero-stiffness motion (a mechanism,
// e.g. a flat cloth bending) has no restoring force, and is reported in `error`.
//
// Method: subspace iteration with Rayleigh-Ritz (Bathe, Finite Element Procedures, 11.6) on
// (K + sigma M)^-1 M, four vectors, sparse LDL^T factorisation of K + sigma M (sigma > 0 makes
// it positive definite although K is singular for a free body); converged when omega_1 changes
// by less than 1e-10 relative.
LowestMode lowest_elastic_mode(const Model& model, int body);

}  // namespace mass_spring_sim
