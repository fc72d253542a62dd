#include "stability.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "mass_spring_sim/core/forces.h"

namespace mass_spring_sim {

double critical_time_step(double omega_max_rad_per_s, double damping_ratio) {
  if (!(omega_max_rad_per_s > 0.0)) return std::numeric_limits<double>::infinity();
  const double xi = std::max(0.0, damping_ratio);
  // Eq. 9 with the lagged-damping correction.
  return (2.0 / omega_max_rad_per_s) * (std::sqrt(1.0 + xi * xi) - xi);
}

namespace {

// Upper bounds [N/m] on the entries of one spring's stiffness block
//   K_s = k e e^T + t (I - e e^T),  t = k (1 - l0/l)   (t: the tension, or geometric, term):
//   |K_s|_ab <= |k - t| |e_a| |e_b| + |t| delta_ab.
struct SpringBlockBound {
  double k_minus_t;  // |k - t|
  double t;          // |t|
  double e[3];       // |e_x|, |e_y|, |e_z|
};

bool spring_bound(const Springs& springs, int s, const Matrix3Xd& x, SpringBlockBound* b) {
  const double k = springs.stiffness[s];
  if (k <= 0.0) return false;
  const Eigen::Vector3d r = x.col(springs.i[s]) - x.col(springs.j[s]);
  const double l = r.norm();
  if (l < kMinSpringLength) return false;  // no direction: no force at all (forces.h)
  const double t = k * (1.0 - springs.rest_length[s] / l);
  *b = SpringBlockBound{std::abs(k - t), std::abs(t),
                        {std::abs(r.x()) / l, std::abs(r.y()) / l, std::abs(r.z()) / l}};
  return true;
}

}  // namespace

StabilityEstimate estimate_critical_time_step(const Springs& springs,
                                              const std::vector<double>& mass,
                                              const std::vector<std::uint8_t>& fixed,
                                              const Matrix3Xd& x, TimeStepBound bound) {
  const int n = static_cast<int>(mass.size());
  // (1) Block Gershgorin: row_sum[i] = sum_{s at i} k_eff,s (1/m_i + [j free]/sqrt(m_i m_j)),
  // a bound on the row's block norms of A = M^-1/2 K M^-1/2 (each spring block has spectral
  // norm k_eff,s = k max(1, |1 - l0/l|)).
  std::vector<double> row_sum(n, 0.0);
  double max_d_over_k = 0.0;
  for (int s = 0; s < springs.size(); ++s) {
    const int a = springs.i[s];
    const int b = springs.j[s];
    const double k = springs.stiffness[s];
    if (k <= 0.0) continue;
    const double l = (x.col(a) - x.col(b)).norm();
    if (l < kMinSpringLength) continue;  // no direction: no force at all (forces.h)
    const double tension = std::max(1.0, std::abs(1.0 - springs.rest_length[s] / l));
    const double k_eff = k * tension;
    const bool free_a = !fixed[a];
    const bool free_b = !fixed[b];
    if (free_a || free_b) max_d_over_k = std::max(max_d_over_k, springs.damping[s] / k);
    const double coupling = (free_a && free_b) ? 1.0 / std::sqrt(mass[a] * mass[b]) : 0.0;
    if (free_a) row_sum[a] += k_eff * (1.0 / mass[a] + coupling);
    if (free_b) row_sum[b] += k_eff * (1.0 / mass[b] + coupling);
  }
  double omega2 = 0.0;
  for (double r : row_sum) omega2 = std::max(omega2, r);

  // (2) Refinement, per degree of freedom: for the non-negative matrix |A| of entry bounds and
  // any positive vector v, rho(A) <= rho(|A|) <= max_k (|A| v)_k / v_k (Collatz-Wielandt).
  // v = 1 is the scalar Gershgorin bound, which sees the springs' directions (an x-spring does
  // not load the y rows); power iteration on |A| moves v toward its Perron vector and the bound
  // toward rho(|A|). Every iterate gives a valid bound: we keep the smallest. Never optimistic.
  if (omega2 > 0.0 && bound == TimeStepBound::kCurrentConfiguration) {
    std::vector<double> v(3 * n, 1.0), w(3 * n);
    for (int it = 0; it < kStabilityRefinements; ++it) {
      std::fill(w.begin(), w.end(), 0.0);
      for (int s = 0; s < springs.size(); ++s) {
        SpringBlockBound bb;
        if (!spring_bound(springs, s, x, &bb)) continue;
        const int a = springs.i[s];
        const int b = springs.j[s];
        const bool free_a = !fixed[a], free_b = !fixed[b];
        const double inv_ma = 1.0 / mass[a], inv_mb = 1.0 / mass[b];
        const double coupling = 1.0 / std::sqrt(mass[a] * mass[b]);
        for (int r = 0; r < 3; ++r) {
          for (int c = 0; c < 3; ++c) {
            const double entry = bb.k_minus_t * bb.e[r] * bb.e[c] + (r == c ? bb.t : 0.0);
            if (entry == 0.0) continue;
            if (free_a) {
              w[3 * a + r] += entry * inv_ma * v[3 * a + c];
              if (free_b) w[3 * a + r] += entry * coupling * v[3 * b + c];
            }
            if (free_b) {
              w[3 * b + r] += entry * inv_mb * v[3 * b + c];
              if (free_a) w[3 * b + r] += entry * coupling * v[3 * a + c];
            }
          }
        }
      }
      double bound = 0.0, w_max = 0.0;
      for (int k = 0; k < 3 * n; ++k) {
        if (fixed[k / 3]) continue;
        bound = std::max(bound, w[k] / v[k]);
        w_max = std::max(w_max, w[k]);
      }
      omega2 = std::min(omega2, bound);
      if (w_max <= 0.0) break;
      // Next v: the normalised product, kept strictly positive (any positive v is valid).
      for (int k = 0; k < 3 * n; ++k) v[k] = std::max(w[k] / w_max, 1e-6);
    }
  }
  StabilityEstimate est;
  est.omega_max_rad_per_s = std::sqrt(omega2);
  // Damping ratio of a mode with spring damping D = beta K: xi = beta omega / 2.
  est.damping_ratio = 0.5 * max_d_over_k * est.omega_max_rad_per_s;
  est.critical_time_step_s = critical_time_step(est.omega_max_rad_per_s, est.damping_ratio);
  return est;
}

}  // namespace mass_spring_sim
