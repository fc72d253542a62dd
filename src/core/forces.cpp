#include "mass_spring_sim/core/forces.h"

#include <algorithm>
#include <cmath>

namespace mass_spring_sim {

namespace {

// The spring loop of Eqs. 1-2. `Velocity` gives the relative velocity (v_i - v_j) of a spring's
// ends from their flat offsets a = 3i, b = 3j; it is only called when `with_damping` is true.
template <typename Velocity>
inline void spring_loop(const Springs& springs, const Matrix3Xd& x, bool with_damping,
                        Velocity relative_velocity, Matrix3Xd& f) {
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

Eigen::Vector3d spring_force_on_j(const Springs& springs, int s, const Matrix3Xd& x,
                                  const Matrix3Xd& v) {
  const int i = springs.i[s], j = springs.j[s];
  const Eigen::Vector3d r = x.col(i) - x.col(j);
  const double l = std::sqrt(r.x() * r.x() + r.y() * r.y() + r.z() * r.z());
  if (l < kMinSpringLength) return Eigen::Vector3d::Zero();
  const double inv_l = 1.0 / l;
  const Eigen::Vector3d dv = v.col(i) - v.col(j);
  // Eq. 1, k (l - l0), positive in tension, plus Eq. 2, d ((v_i - v_j) . e).
  const double magnitude = springs.stiffness[s] * (l - springs.rest_length[s]) +
                           springs.damping[s] * dv.dot(r) * inv_l;
  return Eigen::Vector3d(magnitude * r.x() * inv_l, magnitude * r.y() * inv_l,
                         magnitude * r.z() * inv_l);
}

void add_spring_forces(const Springs& springs, const Matrix3Xd& x,
                       const Matrix3Xd& x_prev, double inv_dt, bool with_damping,
                       Matrix3Xd& f) {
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

void add_spring_forces_at_velocity(const Springs& springs, const Matrix3Xd& x,
                                   const Matrix3Xd& v, bool with_damping,
                                   Matrix3Xd& f) {
  const double* __restrict pv = v.data();
  spring_loop(springs, x, with_damping,
              [pv](int a, int b, double* vx, double* vy, double* vz) {
                *vx = pv[a] - pv[b];
                *vy = pv[a + 1] - pv[b + 1];
                *vz = pv[a + 2] - pv[b + 2];
              },
              f);
}

void for_each_chunk_impl(int threads, int n, void (*call)(void*, int, int, int), void* context) {
  threads = std::max(1, std::min(threads, kMaxThreads));
  // One chunk per requested thread, whatever OpenMP grants: the split never depends on it.
#pragma omp parallel for num_threads(threads) schedule(static, 1)
  for (int t = 0; t < threads; ++t) {
    const int begin = static_cast<int>(static_cast<long long>(n) * t / threads);
    const int end = static_cast<int>(static_cast<long long>(n) * (t + 1) / threads);
    call(context, t, begin, end);
  }
}

void build_incidence(const Springs& springs, int node_count, SpringIncidence* out) {
  out->offsets.assign(node_count + 1, 0);
  for (int s = 0; s < springs.size(); ++s) {
    ++out->offsets[springs.i[s] + 1];
    ++out->offsets[springs.j[s] + 1];
  }
  for (int n = 0; n < node_count; ++n) out->offsets[n + 1] += out->offsets[n];
  out->end.resize(2 * springs.size());
  std::vector<int> fill(out->offsets.begin(), out->offsets.end() - 1);
  for (int s = 0; s < springs.size(); ++s) {  // ascending s per node: a fixed summation order
    out->end[fill[springs.i[s]]++] = 2 * s;
    out->end[fill[springs.j[s]]++] = 2 * s + 1;
  }
}

namespace {

// Pass 1 of the gather form over springs [begin, end).
void spring_force_range(const Springs& springs, const double* __restrict px,
                        const double* __restrict pp, double inv_dt, bool with_damping,
                        double* __restrict F, int begin, int end) {
  const int* __restrict si = springs.i.data();
  const int* __restrict sj = springs.j.data();
  const double* __restrict k = springs.stiffness.data();
  const double* __restrict d = springs.damping.data();
  const double* __restrict l0 = springs.rest_length.data();
  for (int s = begin; s < end; ++s) {
    const int a = 3 * si[s];
    const int b = 3 * sj[s];
    const double rx = px[a] - px[b];
    const double ry = px[a + 1] - px[b + 1];
    const double rz = px[a + 2] - px[b + 2];
    const double l2 = rx * rx + ry * ry + rz * rz;
    // No direction below kMinSpringLength: no force (a select, so the loop stays branch-free).
    const bool has_direction = l2 >= kMinSpringLength * kMinSpringLength;
    const double l = std::sqrt(has_direction ? l2 : 1.0);
    const double inv_l = 1.0 / l;
    double magnitude = k[s] * (l - l0[s]);  // Eq. 1
    if (with_damping) {  // Eq. 2, lagged velocity (x - x_prev) / dt
      const double vx = (px[a] - pp[a]) - (px[b] - pp[b]);
      const double vy = (px[a + 1] - pp[a + 1]) - (px[b + 1] - pp[b + 1]);
      const double vz = (px[a + 2] - pp[a + 2]) - (px[b + 2] - pp[b + 2]);
      magnitude += d[s] * inv_dt * (vx * rx + vy * ry + vz * rz) * inv_l;
    }
    const double scale = has_direction ? magnitude * inv_l : 0.0;
    F[3 * s] = scale * rx;
    F[3 * s + 1] = scale * ry;
    F[3 * s + 2] = scale * rz;
  }
}

}  // namespace

void spring_forces_per_spring(const Springs& springs, const Matrix3Xd& x,
                              const Matrix3Xd& x_prev, double inv_dt, bool with_damping,
                              int threads, Matrix3Xd& spring_force) {
  const int n = springs.size();
  const double* px = x.data();
  const double* pp = x_prev.data();
  double* F = spring_force.data();
  if (threads <= 1) {  // no OpenMP region at all: entering one costs about a microsecond
    spring_force_range(springs, px, pp, inv_dt, with_damping, F, 0, n);
    return;
  }
  for_each_chunk(threads, n, [&](int, int begin, int end) {
    spring_force_range(springs, px, pp, inv_dt, with_damping, F, begin, end);
  });
}

namespace {

// 1/2 k (l - l0)^2 [J] of springs [begin, end), and the largest strain |l - l0| / l0 (springs
// with l0 > 0) into *strain. Spring s adds to partial sum s % kEnergyLanes, and the partial sums
// are added in lane order at the end: kEnergyLanes independent additions (one add after another
// left the loop waiting on the adder's latency, docs/performance.md, "Measured reasons"), the
// same for any thread count.
// One compiled body for diagnostics and the blow-up check (noinline, strain always): copies of
// a loop can be compiled to other bits (GCC forms FMAs per loop body), and the check must have
// diagnostics' bits.
[[gnu::noinline]] double elastic_energy_range(const Springs& springs, const Matrix3Xd& x,
                                              int begin, int end, double* strain) {
  const int* __restrict I = springs.i.data();
  const int* __restrict J = springs.j.data();
  const double* __restrict K = springs.stiffness.data();
  const double* __restrict L0 = springs.rest_length.data();
  const double* __restrict X = x.data();
  double sum[kEnergyLanes] = {0.0};
  double largest[kEnergyLanes] = {0.0};
  const auto lane = [&](int s, int k) {
    const int a = 3 * I[s], b = 3 * J[s];
    const double rx = X[a] - X[b], ry = X[a + 1] - X[b + 1], rz = X[a + 2] - X[b + 2];
    const double dl = std::sqrt(rx * rx + ry * ry + rz * rz) - L0[s];
    sum[k] += 0.5 * K[s] * dl * dl;
    // A select, not a branch: |dl| / 0 is computed and dropped for l0 = 0.
    largest[k] = std::max(largest[k], L0[s] > 0.0 ? std::abs(dl) / L0[s] : 0.0);
  };
  int s = begin;
  for (; s + kEnergyLanes <= end; s += kEnergyLanes) {
    for (int k = 0; k < kEnergyLanes; ++k) lane(s + k, k);
  }
  for (int k = 0; s < end; ++s, ++k) lane(s, k);
  double energy = 0.0;
  for (int k = 0; k < kEnergyLanes; ++k) {
    energy += sum[k];
    *strain = std::max(*strain, largest[k]);
  }
  return energy;
}

}  // namespace

void spring_energy_and_strain(const Springs& springs, const Matrix3Xd& x,
                              double* elastic_energy_j, double* max_strain) {
  double energy = 0.0;
  double strain = 0.0;
  for (int c = 0; c < energy_chunks(springs.size()); ++c) {
    const int begin = c * kEnergyChunk;
    const int end = std::min(springs.size(), begin + kEnergyChunk);
    energy += elastic_energy_range(springs, x, begin, end, &strain);
  }
  *elastic_energy_j = energy;
  *max_strain = strain;
}

double spring_elastic_energy_chunk(const Springs& springs, const Matrix3Xd& x,
                                   int chunk) {
  const int begin = chunk * kEnergyChunk;
  const int end = std::min(springs.size(), begin + kEnergyChunk);
  double strain = 0.0;
  return elastic_energy_range(springs, x, begin, end, &strain);
}

}  // namespace mass_spring_sim
