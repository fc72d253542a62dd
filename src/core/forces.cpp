#include "mass_spring_sim/core/forces.h"

#include <algorithm>
#include <cmath>

namespace mass_spring_sim {

void add_spring_forces(const Springs& springs, const Eigen::Matrix3Xd& x,
                       const Eigen::Matrix3Xd& x_prev, double inv_dt, bool with_damping,
                       Eigen::Matrix3Xd& f) {
  const int n = springs.size();
  const int* __restrict si = springs.i.data();
  const int* __restrict sj = springs.j.data();
  const double* __restrict k = springs.stiffness.data();
  const double* __restrict d = springs.damping.data();
  const double* __restrict l0 = springs.rest_length.data();
  const double* __restrict px = x.data();
  const double* __restrict pp = x_prev.data();
  double* __restrict pf = f.data();
  for (int s = 0; s < n; ++s) {
    const int a = 3 * si[s];
    const int b = 3 * sj[s];
    // r = x_i - x_j, l = |r|, e = r / l
    const double rx = px[a] - px[b];
    const double ry = px[a + 1] - px[b + 1];
    const double rz = px[a + 2] - px[b + 2];
    const double l = std::sqrt(rx * rx + ry * ry + rz * rz);
    if (l < kMinSpringLength) continue;  // no direction: no force, never NaN
    const double inv_l = 1.0 / l;
    // Eq. 1: elastic force magnitude k (l - l0), positive in tension.
    double magnitude = k[s] * (l - l0[s]);
    if (with_damping) {
      // Eq. 2: d ((v_i - v_j) . e) with the lagged velocity v = (x - x_prev) / dt.
      const double vx = (px[a] - pp[a]) - (px[b] - pp[b]);
      const double vy = (px[a + 1] - pp[a + 1]) - (px[b + 1] - pp[b + 1]);
      const double vz = (px[a + 2] - pp[a + 2]) - (px[b + 2] - pp[b + 2]);
      magnitude += d[s] * inv_dt * (vx * rx + vy * ry + vz * rz) * inv_l;
    }
    const double fx = magnitude * rx * inv_l;
    const double fy = magnitude * ry * inv_l;
    const double fz = magnitude * rz * inv_l;
    // f_j = +magnitude e (pulled toward i when stretched), f_i = -f_j.
    pf[b] += fx;
    pf[b + 1] += fy;
    pf[b + 2] += fz;
    pf[a] -= fx;
    pf[a + 1] -= fy;
    pf[a + 2] -= fz;
  }
}

void spring_energy_and_strain(const Springs& springs, const Eigen::Matrix3Xd& x,
                              double* elastic_energy_j, double* max_strain) {
  double energy = 0.0;
  double strain = 0.0;
  for (int s = 0; s < springs.size(); ++s) {
    const double l = (x.col(springs.i[s]) - x.col(springs.j[s])).norm();
    const double dl = l - springs.rest_length[s];
    energy += 0.5 * springs.stiffness[s] * dl * dl;
    if (springs.rest_length[s] > 0.0) {
      strain = std::max(strain, std::abs(dl) / springs.rest_length[s]);
    }
  }
  *elastic_energy_j = energy;
  *max_strain = strain;
}

}  // namespace mass_spring_sim
