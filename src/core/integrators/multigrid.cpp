// Smoothed-aggregation multigrid: see multigrid.h.
#include "multigrid.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

namespace mass_spring_sim {

namespace {

using Sparse = AggregationMultigrid::Sparse;
using Rows3 = AggregationMultigrid::Rows3;

// y = a x (add = false) or y += a x, three right-hand sides at once; no allocation.
void multiply(const Sparse& a, const Rows3& x, Rows3& y, bool add) {
  const int* outer = a.outerIndexPtr();
  const int* inner = a.innerIndexPtr();
  const double* value = a.valuePtr();
  for (int i = 0; i < a.rows(); ++i) {
    double s0 = 0.0, s1 = 0.0, s2 = 0.0;
    for (int k = outer[i]; k < outer[i + 1]; ++k) {
      const double v = value[k];
      const int j = inner[k];
      s0 += v * x(j, 0);
      s1 += v * x(j, 1);
      s2 += v * x(j, 2);
    }
    if (add) {
      y(i, 0) += s0;
      y(i, 1) += s1;
      y(i, 2) += s2;
    } else {
      y(i, 0) = s0;
      y(i, 1) = s1;
      y(i, 2) = s2;
    }
  }
}

// One Gauss-Seidel sweep on a x = b, rows in order (forward) or in reverse.
void gauss_seidel(const Sparse& a, const Eigen::VectorXd& inv_diag, const Rows3& b, Rows3& x,
                  bool forward) {
  const int* outer = a.outerIndexPtr();
  const int* inner = a.innerIndexPtr();
  const double* value = a.valuePtr();
  const int n = static_cast<int>(a.rows());
  for (int q = 0; q < n; ++q) {
    const int i = forward ? q : n - 1 - q;
    double s0 = b(i, 0), s1 = b(i, 1), s2 = b(i, 2);
    for (int k = outer[i]; k < outer[i + 1]; ++k) {
      const int j = inner[k];
      if (j == i) continue;
      const double v = value[k];
      s0 -= v * x(j, 0);
      s1 -= v * x(j, 1);
      s2 -= v * x(j, 2);
    }
    x(i, 0) = s0 * inv_diag[i];
    x(i, 1) = s1 * inv_diag[i];
    x(i, 2) = s2 * inv_diag[i];
  }
}

// The aggregates of a's strong graph (|a_ij| >= theta max_k |a_ik| over row i's off-diagonal
// entries: relative to the row's largest, so that a lattice node with 26 springs is as connected
// as a cloth node with 8): first every node whose strong neighbours are all still free starts
// one with them; a node left over joins the aggregate of its strongest aggregated neighbour;
// what is left then starts its own. Returns the count; agg[i] is node i's aggregate.
int aggregate(const Sparse& a, double theta, std::vector<int>& agg) {
  const int n = static_cast<int>(a.rows());
  const int* outer = a.outerIndexPtr();
  const int* inner = a.innerIndexPtr();
  const double* value = a.valuePtr();
  std::vector<double> row_max(n, 0.0);
  for (int i = 0; i < n; ++i)
    for (int k = outer[i]; k < outer[i + 1]; ++k)
      if (inner[k] != i) row_max[i] = std::max(row_max[i], std::abs(value[k]));
  auto strong = [&](int i, int k) {
    return inner[k] != i && row_max[i] > 0.0 && std::abs(value[k]) >= theta * row_max[i];
  };
  agg.assign(n, -1);
  int count = 0;
  for (int i = 0; i < n; ++i) {
    if (agg[i] >= 0) continue;
    bool all_free = true;
    for (int k = outer[i]; k < outer[i + 1] && all_free; ++k)
      if (strong(i, k) && agg[inner[k]] >= 0) all_free = false;
    if (!all_free) continue;
    agg[i] = count;
    for (int k = outer[i]; k < outer[i + 1]; ++k)
      if (strong(i, k)) agg[inner[k]] = count;
    ++count;
  }
  const std::vector<int> first = agg;
  for (int i = 0; i < n; ++i) {
    if (agg[i] >= 0) continue;
    double best = 0.0;
    for (int k = outer[i]; k < outer[i + 1]; ++k) {
      if (strong(i, k) && first[inner[k]] >= 0 && std::abs(value[k]) > best) {
        best = std::abs(value[k]);
        agg[i] = first[inner[k]];
      }
    }
  }
  for (int i = 0; i < n; ++i) {
    if (agg[i] >= 0) continue;
    agg[i] = count;
    for (int k = outer[i]; k < outer[i + 1]; ++k)
      if (strong(i, k) && agg[inner[k]] < 0) agg[inner[k]] = count;
    ++count;
  }
  return count;
}

}  // namespace

FreeNodeSystem free_node_system(const Model& model, const Springs& springs,
                                const std::vector<std::uint8_t>& fixed, double h_s,
                                double c_per_s, double damping_per_h) {
  FreeNodeSystem sys;
  const int n = model.node_count();
  sys.compact.assign(n, -1);
  for (int i = 0; i < n; ++i) {
    if (!fixed[i]) {
      sys.compact[i] = static_cast<int>(sys.free_nodes.size());
      sys.free_nodes.push_back(i);
    }
  }
  const int nf = static_cast<int>(sys.free_nodes.size());
  std::vector<Eigen::Triplet<double>> t;
  t.reserve(nf + 4 * springs.size());
  for (int q = 0; q < nf; ++q) {
    const double m = model.mass[sys.free_nodes[q]];
    t.emplace_back(q, q, m / (h_s * h_s) + c_per_s * m / h_s);
  }
  for (int s = 0; s < springs.size(); ++s) {
    const int a = sys.compact[springs.i[s]], b = sys.compact[springs.j[s]];
    const double w = springs.stiffness[s] + damping_per_h * springs.damping[s];
    if (a >= 0) t.emplace_back(a, a, w);
    if (b >= 0) t.emplace_back(b, b, w);
    if (a >= 0 && b >= 0) {
      t.emplace_back(a, b, -w);
      t.emplace_back(b, a, -w);
    }
  }
  sys.a.resize(nf, nf);
  sys.a.setFromTriplets(t.begin(), t.end());
  return sys;
}

void AggregationMultigrid::build(const Sparse& a, int coarsest_size) {
  levels_.clear();
  levels_.push_back(Level{});
  levels_.back().a = a;
  for (;;) {
    Level& fine = levels_.back();
    const int n = static_cast<int>(fine.a.rows());
    const Eigen::VectorXd diag = fine.a.diagonal();
    fine.inv_diag = diag.cwiseInverse();
    fine.x.setZero(n, 3);
    fine.b.setZero(n, 3);
    fine.r.setZero(n, 3);
    if (n <= coarsest_size) break;
    std::vector<int> agg;
    const int nc = aggregate(fine.a, 0.25, agg);
    if (nc >= n * 9 / 10 || nc == 0) break;  // no longer shrinking: solve here
    std::vector<Eigen::Triplet<double>> t;
    t.reserve(n);
    for (int i = 0; i < n; ++i) t.emplace_back(i, agg[i], 1.0);
    Sparse tentative(n, nc);
    tentative.setFromTriplets(t.begin(), t.end());
    // The largest eigenvalue of D^-1 A by power iteration (from a fixed start), for the damping
    // of the prolongation's Jacobi pass, 4 / (3 rho).
    Eigen::VectorXd v(n), w(n);
    for (int i = 0; i < n; ++i) v[i] = 1.0 + static_cast<double>((i * 7919) % 13) / 13.0;
    double rho = 1.0;
    for (int it = 0; it < 20; ++it) {
      w = fine.inv_diag.cwiseProduct(fine.a * v);
      rho = w.norm() / v.norm();
      v = w / w.norm();
    }
    const double omega = 4.0 / (3.0 * rho);
    const Sparse jacobi = fine.inv_diag.asDiagonal() * fine.a;
    const Sparse smoothed = jacobi * tentative;
    Sparse p = tentative - omega * smoothed;
    p.prune(0.0);
    Sparse pt = p.transpose();
    const Sparse ap = fine.a * p;
    Sparse coarse = pt * ap;
    coarse.prune(0.0);
    fine.p = p;
    fine.pt = pt;
    Level next;
    next.a = coarse;
    levels_.push_back(std::move(next));
  }
  // Coarsening that stalls far above the coarsest size (a graph without strong connections,
  // such as nodes without springs) leaves one level: no correction.
  if (levels_.back().a.rows() > 16 * coarsest_size) levels_.resize(1);
  coarsest_inverse_.resize(0, 0);
  inv_column_sum_.resize(0);
  if (levels_.size() > 1) {
    const Eigen::VectorXd ones = Eigen::VectorXd::Ones(levels_[0].a.rows());
    inv_column_sum_ = (levels_[0].pt * ones).cwiseInverse();
    coarsest_inverse_ = Eigen::MatrixXd(levels_.back().a).inverse();
  }
}

void AggregationMultigrid::cycle(int level) {
  Level& l = levels_[level];
  if (level + 1 == static_cast<int>(levels_.size())) {
    l.x.noalias() = coarsest_inverse_ * l.b;
    return;
  }
  Level& next = levels_[level + 1];
  l.x.setZero();
  gauss_seidel(l.a, l.inv_diag, l.b, l.x, true);
  multiply(l.a, l.x, l.r, false);
  l.r = l.b - l.r;
  multiply(l.pt, l.r, next.b, false);
  cycle(level + 1);
  multiply(l.p, next.x, l.x, true);
  gauss_seidel(l.a, l.inv_diag, l.b, l.x, false);
}

void AggregationMultigrid::smooth_part(const Rows3& v, Rows3& out) {
  if (levels_.size() < 2) {
    out = v;
    return;
  }
  Level& next = levels_[1];
  multiply(levels_[0].pt, v, next.b, false);
  for (int j = 0; j < next.b.rows(); ++j) next.b.row(j) *= inv_column_sum_[j];
  multiply(levels_[0].p, next.b, out, false);
}

void AggregationMultigrid::coarse_correction(const Rows3& r, Rows3& e) {
  if (levels_.size() < 2) {
    e.setZero();
    return;
  }
  multiply(levels_[0].pt, r, levels_[1].b, false);
  cycle(1);
  multiply(levels_[0].p, levels_[1].x, e, false);
}

}  // namespace mass_spring_sim
