#include "mass_spring_sim/core/forces.h"

#include <algorithm>
#include <cmath>

namespace mass_spring_sim {

namespace {

// The spring loop of Eqs. 1-2. `Velocity` gives the relative velocity (v_i - v_j) of a spring's
// ends from their flat offsets a = 3i, b = 3j; it is only called when `with_damping` is true.
template <typename Velocity>
inline void spring_loop(const Springs& springs, const Eigen::Matrix3Xd& x, bool with_damping,
                        Velocity relative_velocity, Eigen::Matrix3Xd& f) {
  const int n = springs.size();
  const int* __restrict si = springs.i.data();
  const int* __restrict sj = springs.j.data();
  const double* __restrict k = springs.stiffness.data();
  const double* __restrict d = springs.damping.data();
  const double* __restrict l0 = springs.rest_length.data();
  const double* __restrict px = x.data();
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
      // Eq. 2: d ((v_i - v_j) . e)
      double vx, vy, vz;
      relative_velocity(a, b, &vx, &vy, &vz);
      magnitude += d[s] * (vx * rx + vy * ry + vz * rz) * inv_l;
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

}  // namespace

void add_spring_forces(const Springs& springs, const Eigen::Matrix3Xd& x,
                       const Eigen::Matrix3Xd& x_prev, double inv_dt, bool with_damping,
                       Eigen::Matrix3Xd& f) {
  const double* __restrict px = x.data();
  const double* __restrict pp = x_prev.data();
  // Lagged velocity v = (x - x_prev) / dt.
  spring_loop(springs, x, with_damping,
              [px, pp, inv_dt](int a, int b, double* vx, double* vy, double* vz) {
                *vx = ((px[a] - pp[a]) - (px[b] - pp[b])) * inv_dt;
                *vy = ((px[a + 1] - pp[a + 1]) - (px[b + 1] - pp[b + 1])) * inv_dt;
                *vz = ((px[a + 2] - pp[a + 2]) - (px[b + 2] - pp[b + 2])) * inv_dt;
              },
              f);
}

void add_spring_forces_at_velocity(const Springs& springs, const Eigen::Matrix3Xd& x,
                                   const Eigen::Matrix3Xd& v, bool with_damping,
                                   Eigen::Matrix3Xd& f) {
  const double* __restrict pv = v.data();
  spring_loop(springs, x, with_damping,
              [pv](int a, int b, double* vx, double* vy, double* vz) {
                *vx = pv[a] - pv[b];
                *vy = pv[a + 1] - pv[b + 1];
                *vz = pv[a + 2] - pv[b + 2];
              },
              f);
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
