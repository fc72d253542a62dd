// Critical time step of the central-difference scheme, paper Eq. 9: dt <= dt_cr = 2 / omega_max,
// with the damping correction dt_cr = (2 / omega_max) (sqrt(1 + xi^2) - xi) for lagged spring
// damping (Bathe, Finite Element Procedures, 9.2).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "mass_spring_sim/core/model.h"
#include "mass_spring_sim/core/unaligned.h"
#include "mass_spring_sim/core/world_state.h"

namespace mass_spring_sim {

// Power-iteration refinements of the bound (stability.cpp); each costs one pass over the springs.
constexpr int kStabilityRefinements = 24;

// Upper bound on omega_max, the smaller of two rigorous bounds (stability.cpp has the details):
// (1) block Gershgorin on M^-1/2 K M^-1/2 over the free degrees of freedom:
//   omega_max^2 <= max_i sum_{s at i} k_eff,s (1/m_i + [j free] / sqrt(m_i m_j)),
//   k_eff,s = k_s max(1, |1 - l0_s / l_s|)  (the tension, or geometric, stiffness term).
// Fixed nodes (`fixed[i] != 0`: pinned, grabbed or cut) have no degrees of freedom: their rows
// are skipped and their off-diagonal blocks vanish;
// (2) Collatz-Wielandt on the matrix of entry bounds |A|, refined by power iteration: within a
// few per cent of rho(|A|), which sees the springs' directions. Never optimistic.
// The damping ratio is bounded by xi = omega_max * max_s(d_s / k_s) / 2 (spring damping is
// stiffness-proportional per spring); environmental damping C = cM is centred in the scheme and
// does not lower the limit.
//
// With bound = kAnyConfiguration only (1) is used: it ignores the directions, so it holds for
// every configuration the body can fold or crumple into, while no spring's |1 - l0/l| exceeds
// max(1, its value now), i.e. no spring compressed below half its rest length. (2) is tight for
// the directions now; a cloth of edge springs only, folded so that a node's four springs line
// up, reaches omega^2 = 8k/m against 4k/m flat: its step shrinks by up to 1/sqrt(2).
StabilityEstimate estimate_critical_time_step(
    const Springs& springs, const std::vector<double>& mass,
    const std::vector<std::uint8_t>& fixed, const Matrix3Xd& x,
    TimeStepBound bound = TimeStepBound::kCurrentConfiguration);

// dt_cr = (2 / omega) (sqrt(1 + xi^2) - xi); +inf for omega <= 0.
double critical_time_step(double omega_max_rad_per_s, double damping_ratio);

}  // namespace mass_spring_sim
