#include "mass_spring_sim/core/stability.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace mass_spring_sim {

double critical_time_step(double omega_max_rad_per_s, double damping_ratio) {
  if (!(omega_max_rad_per_s > 0.0)) return std::numeric_limits<double>::infinity();
  const double xi = std::max(0.0, damping_ratio);
  // Eq. 9 with the lagged-damping correction.
  return (2.0 / omega_max_rad_per_s) * (std::sqrt(1.0 + xi * xi) - xi);
}

StabilityEstimate estimate_critical_time_step(const Springs& springs,
                                              const std::vector<double>& mass,
                                              const std::vector<std::uint8_t>& fixed,
                                              const Eigen::Matrix3Xd& x) {
  // row_sum[i] = sum_{s at i} k_eff,s (1/m_i + [j free]/sqrt(m_i m_j)), a bound on the row's
  // block norms of M^-1/2 K M^-1/2 (each spring block k e e^T + k (1 - l0/l)(I - e e^T) has
  // spectral norm k_eff,s).
  std::vector<double> row_sum(mass.size(), 0.0);
  double max_d_over_k = 0.0;
  for (int s = 0; s < springs.size(); ++s) {
    const int a = springs.i[s];
    const int b = springs.j[s];
    const double k = springs.stiffness[s];
    if (k <= 0.0 && springs.damping[s] <= 0.0) continue;
    const double l = (x.col(a) - x.col(b)).norm();
    double tension = 1.0;
    if (l > 0.0) tension = std::max(1.0, std::abs(1.0 - springs.rest_length[s] / l));
    const double k_eff = k * tension;
    const bool free_a = !fixed[a];
    const bool free_b = !fixed[b];
    if (k > 0.0 && (free_a || free_b)) {
      max_d_over_k = std::max(max_d_over_k, springs.damping[s] / k);
    }
    const double coupling = (free_a && free_b) ? 1.0 / std::sqrt(mass[a] * mass[b]) : 0.0;
    if (free_a) row_sum[a] += k_eff * (1.0 / mass[a] + coupling);
    if (free_b) row_sum[b] += k_eff * (1.0 / mass[b] + coupling);
  }
  double omega2 = 0.0;
  for (double r : row_sum) omega2 = std::max(omega2, r);
  StabilityEstimate est;
  est.omega_max_rad_per_s = std::sqrt(omega2);
  // Damping ratio of a mode with spring damping D = beta K: xi = beta omega / 2.
  est.damping_ratio = 0.5 * max_d_over_k * est.omega_max_rad_per_s;
  est.critical_time_step_s = critical_time_step(est.omega_max_rad_per_s, est.damping_ratio);
  return est;
}

}  // namespace mass_spring_sim
