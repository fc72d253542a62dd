#include "modes.h"

#include <Eigen/Geometry>
#include <Eigen/Eigenvalues>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <cmath>
#include <random>

#include "mass_spring_sim/core/forces.h"
#include "spring_block.h"

namespace mass_spring_sim {

namespace {

using Sparse = Eigen::SparseMatrix<double>;

// Rigid motions u(x) = t + w x (x - c) of the body that keep its pinned nodes still, restricted
// to the free degrees of freedom and made M-orthonormal. Columns: 0..6 (collinear or pinned
// bodies have fewer). `x` holds the body's initial positions, `free_index` maps a local node to
// its first free degree of freedom (or -1 when pinned).
Eigen::MatrixXd rigid_modes(const Matrix3Xd& x, const std::vector<int>& free_index,
                            const Eigen::VectorXd& m_diag) {
  const int nodes = static_cast<int>(x.cols());
  const Eigen::Vector3d c = x.rowwise().mean();
  const double size = std::max((x.colwise() - c).colwise().norm().maxCoeff(), 1e-300);
  // basis(3 node + a, q): translation q = 0..2, rotation about axis q - 3, scaled by the size
  // so that both kinds are of order one.
  Eigen::MatrixXd basis = Eigen::MatrixXd::Zero(3 * nodes, 6);
  for (int n = 0; n < nodes; ++n) {
    const Eigen::Vector3d r = (x.col(n) - c) / size;
    for (int q = 0; q < 3; ++q) {
      basis(3 * n + q, q) = 1.0;
      basis.block<3, 1>(3 * n, 3 + q) = Eigen::Vector3d::Unit(q).cross(r);
    }
  }
  // The combinations that vanish on the pinned nodes: the null space of G^T G, G = the pinned
  // rows of the basis.
  Eigen::Matrix<double, 6, 6> gtg = Eigen::Matrix<double, 6, 6>::Zero();
  for (int n = 0; n < nodes; ++n) {
    if (free_index[n] >= 0) continue;
    const Eigen::Matrix<double, 3, 6> g = basis.block<3, 6>(3 * n, 0);
    gtg += g.transpose() * g;
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> eig(gtg);
  const double tol = 1e-9 * std::max(1.0, eig.eigenvalues().maxCoeff());
  const int dofs = static_cast<int>(m_diag.size());
  Eigen::MatrixXd r(dofs, 6);
  int kept = 0;
  for (int q = 0; q < 6; ++q) {
    if (eig.eigenvalues()[q] > tol) continue;
    const Eigen::VectorXd full = basis * eig.eigenvectors().col(q);
    Eigen::VectorXd v(dofs);
    for (int n = 0; n < nodes; ++n) {
      if (free_index[n] >= 0) v.segment<3>(free_index[n]) = full.segment<3>(3 * n);
    }
    // Gram-Schmidt in the M inner product; a motion that is already spanned (a rotation about
    // the axis of a straight rope moves nothing) is dropped.
    const double norm0 = std::sqrt(v.dot(m_diag.cwiseProduct(v)));
    for (int p = 0; p < kept; ++p) v -= r.col(p) * r.col(p).dot(m_diag.cwiseProduct(v));
    const double norm = std::sqrt(v.dot(m_diag.cwiseProduct(v)));
    if (!(norm > 1e-8 * norm0)) continue;
    r.col(kept++) = v / norm;
  }
  return r.leftCols(kept);
}

// K of body `b` at positions `x` over its free degrees of freedom (free_index: the first of a
// free node's three, -1 for a pinned node): one 3x3 block per spring and node pair, with the
// geometric (tension) term.
Sparse free_stiffness(const Model& model, const Body& b, const Matrix3Xd& x,
                      const std::vector<int>& free_index, int dofs) {
  std::vector<Eigen::Triplet<double>> triplets;
  triplets.reserve(static_cast<std::size_t>(b.spring_count) * 36);
  for (int s = b.first_spring; s < b.first_spring + b.spring_count; ++s) {
    const double k = model.springs.stiffness[s];
    const int i = model.springs.i[s] - b.first_node, j = model.springs.j[s] - b.first_node;
    const Eigen::Vector3d d = x.col(i) - x.col(j);
    const double l = d.norm();
    if (k <= 0.0 || l < kMinSpringLength) continue;
    const Eigen::Matrix3d ks =
        spring_stiffness_block(k, model.springs.rest_length[s], d, l, /*clamp=*/false);
    const int fi = free_index[i], fj = free_index[j];
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) {
        if (fi >= 0) triplets.emplace_back(fi + r, fi + c, ks(r, c));
        if (fj >= 0) triplets.emplace_back(fj + r, fj + c, ks(r, c));
        if (fi >= 0 && fj >= 0) {
          triplets.emplace_back(fi + r, fj + c, -ks(r, c));
          triplets.emplace_back(fj + r, fi + c, -ks(r, c));
        }
      }
    }
  }
  Sparse K(dofs, dofs);
  K.setFromTriplets(triplets.begin(), triplets.end());
  return K;
}

// Subspace inverse iteration of `p` vectors for the lowest eigenpair of K x = lambda M x,
// M = diag(m_diag), the rigid modes R deflated, `solver` factoring K + a small shift times M;
// fills out->ok and omega, or out->error.
void iterate_lowest(const Sparse& K, const Eigen::SimplicialLDLT<Sparse>& solver,
                    const Eigen::MatrixXd& R, const Eigen::VectorXd& m_diag, int p,
                    double lambda_mean, LowestMode* out_ptr) {
  LowestMode& out = *out_ptr;
  const int dofs = static_cast<int>(m_diag.size());
  auto deflate = [&R, &m_diag](Eigen::MatrixXd& v) {
    if (R.cols() > 0) v -= R * (R.transpose() * (m_diag.asDiagonal() * v));
  };
  // A fixed seed: the same scene gives the same omega_1, bit for bit.
  std::mt19937 rng(12345);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  Eigen::MatrixXd X(dofs, p);
  for (int c = 0; c < p; ++c)
    for (int d = 0; d < dofs; ++d) X(d, c) = uniform(rng);
  deflate(X);
  double previous = -1.0;
  constexpr int kMaxIterations = 500;
  for (int it = 1; it <= kMaxIterations; ++it) {
    Eigen::MatrixXd Y = solver.solve(m_diag.asDiagonal() * X);
    deflate(Y);
    const Eigen::MatrixXd kr = Y.transpose() * (K * Y);
    const Eigen::MatrixXd mr = Y.transpose() * (m_diag.asDiagonal() * Y);
    Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> ritz(kr, mr);
    if (ritz.info() != Eigen::Success) {
      out.error = "the mode iteration broke down";
      return;
    }
    X = Y * ritz.eigenvectors();
    const double lambda = ritz.eigenvalues()[0];
    out.iterations = it;
    // Ritz values bound the eigenvalues from above: one this small is a zero mode.
    if (!(lambda > 1e-12 * lambda_mean)) {
      out.error = "the body deforms without any restoring force besides rigid motion (a "
                  "mechanism, e.g. a flat cloth or a straight rope bending): its lowest elastic "
                  "mode has zero frequency";
      return;
    }
    if (previous >= 0.0 && std::abs(lambda - previous) <= 1e-10 * lambda) {
      out.ok = true;
      out.omega_rad_per_s = std::sqrt(lambda);
      return;
    }
    previous = lambda;
  }
  out.error = "the lowest mode did not converge in 500 iterations";
  return;
}

}  // namespace

LowestMode lowest_elastic_mode(const Model& model, int body) {
  LowestMode out;
  const Body& b = model.bodies[body];
  std::vector<int> free_index(b.node_count, -1);
  int dofs = 0;
  for (int n = 0; n < b.node_count; ++n) {
    if (!model.initially_pinned[b.first_node + n]) {
      free_index[n] = dofs;
      dofs += 3;
    }
  }
  if (dofs == 0) {
    out.error = "every node is pinned: the body has no vibration mode";
    return out;
  }
  Eigen::VectorXd m_diag(dofs);
  for (int n = 0; n < b.node_count; ++n) {
    if (free_index[n] >= 0)
      m_diag.segment<3>(free_index[n]).setConstant(model.mass[b.first_node + n]);
  }
  const Matrix3Xd x = model.initial_positions.middleCols(b.first_node, b.node_count);
  const Sparse K = free_stiffness(model, b, x, free_index, dofs);
  const Eigen::MatrixXd R = rigid_modes(x, free_index, m_diag);
  out.rigid_modes = static_cast<int>(R.cols());
  const int p = std::min(4, dofs - out.rigid_modes);
  if (p <= 0) {
    out.error = "the body can only move rigidly: it has no elastic mode";
    return out;
  }
  // Shift: a millionth of the mean eigenvalue trace(M^-1 K) / dofs [1/s^2].
  const double lambda_mean = (K.diagonal().array() / m_diag.array()).sum() / dofs;
  if (!(lambda_mean > 0.0)) {
    out.error = "the body has no stiffness";
    return out;
  }
  Sparse shifted = K;
  for (int d = 0; d < dofs; ++d) shifted.coeffRef(d, d) += 1e-6 * lambda_mean * m_diag[d];
  Eigen::SimplicialLDLT<Sparse> solver(shifted);
  if (solver.info() != Eigen::Success) {
    out.error = "the stiffness matrix cannot be factored (a spring under compression?)";
    return out;
  }
  iterate_lowest(K, solver, R, m_diag, p, lambda_mean, &out);
  return out;
}

}  // namespace mass_spring_sim
