#include "backward_euler.h"

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <algorithm>
#include <cmath>
#include <vector>

#include "mass_spring_sim/core/forces.h"

namespace mass_spring_sim {
namespace tools {

namespace {

struct Setup {
  std::vector<std::uint8_t> fixed;  // shape N
  Matrix3Xd y;               // inertial target, 3 x N
};

Setup setup(const World& w, double h) {
  const State& s = w.state();
  const int n = w.model().node_count();
  Setup out;
  out.fixed.assign(n, 0);
  out.y = s.x;
  const Eigen::Vector3d g = w.model().settings.gravity_m_per_s2;
  for (int i = 0; i < n; ++i) {
    out.fixed[i] = s.pinned[i] || s.grabbed[i] || !s.alive[i];
    if (!out.fixed[i]) out.y.col(i) = s.x.col(i) + h * s.v.col(i) + (h * h) * g;
  }
  return out;
}

// -grad G into f and, when `triplets` is given, the Hessian with each spring's geometric term
// clamped at zero in compression (positive definite) and the damping's Gauss-Newton part.
void assemble(const World& w, const Setup& su, double h, const Matrix3Xd& x,
              Matrix3Xd* f, std::vector<Eigen::Triplet<double>>* triplets) {
  const State& s = w.state();
  const Springs& sp = w.active_springs();
  const int n = w.model().node_count();
  const double c = w.environment_damping_per_s();
  f->setZero(3, n);
  if (triplets) triplets->clear();
  for (int i = 0; i < n; ++i) {
    if (su.fixed[i]) {
      if (triplets)
        for (int r = 0; r < 3; ++r) triplets->emplace_back(3 * i + r, 3 * i + r, 1.0);
      continue;
    }
    const double m = w.model().mass[i];
    f->col(i) = m / (h * h) * (su.y.col(i) - x.col(i)) - m * c / h * (x.col(i) - s.x.col(i));
    if (triplets)
      for (int r = 0; r < 3; ++r)
        triplets->emplace_back(3 * i + r, 3 * i + r, m * (1.0 / (h * h) + c / h));
  }
  for (int k = 0; k < sp.size(); ++k) {
    const int i = sp.i[k], j = sp.j[k];
    const Eigen::Vector3d r = x.col(i) - x.col(j);
    const double l = r.norm();
    if (l < kMinSpringLength) continue;
    const Eigen::Vector3d e = r / l;
    const Eigen::Vector3d rel = (x.col(i) - s.x.col(i)) - (x.col(j) - s.x.col(j));
    // Force on i: -[k (l - l0) + (d/h) e . rel] e (Eqs. 1-2 at the velocity rel / h).
    const Eigen::Vector3d fi =
        -(sp.stiffness[k] * (l - sp.rest_length[k]) + sp.damping[k] / h * e.dot(rel)) * e;
    f->col(i) += fi;
    f->col(j) -= fi;
    if (!triplets) continue;
    const double geometric = std::max(0.0, 1.0 - sp.rest_length[k] / l);
    const Eigen::Matrix3d ee = e * e.transpose();
    const Eigen::Matrix3d b =
        sp.stiffness[k] * (ee + geometric * (Eigen::Matrix3d::Identity() - ee)) +
        sp.damping[k] / h * ee;
    for (int p = 0; p < 3; ++p) {
      for (int q = 0; q < 3; ++q) {
        if (!su.fixed[i]) triplets->emplace_back(3 * i + p, 3 * i + q, b(p, q));
        if (!su.fixed[j]) triplets->emplace_back(3 * j + p, 3 * j + q, b(p, q));
        if (!su.fixed[i] && !su.fixed[j]) {
          triplets->emplace_back(3 * i + p, 3 * j + q, -b(p, q));
          triplets->emplace_back(3 * j + p, 3 * i + q, -b(p, q));
        }
      }
    }
  }
  for (int i = 0; i < n; ++i)
    if (su.fixed[i]) f->col(i).setZero();
}

Matrix3Xd start(const World& w, const Setup& su) {
  const State& s = w.state();
  Matrix3Xd x = su.y;
  for (int i = 0; i < w.model().node_count(); ++i) {
    if (s.alive[i] && (s.pinned[i] || s.grabbed[i])) x.col(i) = s.target.col(i);
  }
  return x;
}

}  // namespace

Matrix3Xd backward_euler_residual(const World& world, double h_s,
                                         const Matrix3Xd& x) {
  const Setup su = setup(world, h_s);
  Matrix3Xd f;
  assemble(world, su, h_s, x, &f, nullptr);
  return f;
}

BackwardEulerStep backward_euler_step(const World& world, double h_s, double tolerance_n) {
  const Setup su = setup(world, h_s);
  const int n = world.model().node_count();
  BackwardEulerStep out;
  out.x = start(world, su);
  Matrix3Xd f;
  std::vector<Eigen::Triplet<double>> triplets;
  Eigen::SparseMatrix<double> a(3 * n, 3 * n);
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt;
  bool analysed = false;
  for (int it = 0; it < 100; ++it) {
    assemble(world, su, h_s, out.x, &f, &triplets);
    out.residual_n = f.cwiseAbs().maxCoeff();
    if (out.residual_n < tolerance_n) {
      out.converged = true;
      break;
    }
    a.setFromTriplets(triplets.begin(), triplets.end());
    if (!analysed) {
      ldlt.analyzePattern(a);
      analysed = true;
    }
    ldlt.factorize(a);
    const Eigen::VectorXd dx = ldlt.solve(Eigen::Map<const Eigen::VectorXd>(f.data(), 3 * n));
    const Eigen::Map<const Matrix3Xd> step(dx.data(), 3, n);
    // Backtracking on the residual's norm: the clamped Hessian is not the exact one.
    const double norm0 = f.norm();
    double alpha = 1.0;
    Matrix3Xd trial, ft;
    for (int ls = 0; ls < 20; ++ls, alpha *= 0.5) {
      trial = out.x + alpha * step;
      assemble(world, su, h_s, trial, &ft, nullptr);
      if (ft.norm() < norm0) break;
    }
    out.x = trial;
    out.newton_iterations = it + 1;
    out.last_correction_m = (alpha * step).colwise().norm().maxCoeff();
    if (out.last_correction_m < 1e-14) {
      assemble(world, su, h_s, out.x, &f, nullptr);
      out.residual_n = f.cwiseAbs().maxCoeff();
      out.converged = true;
      break;
    }
  }
  return out;
}

}  // namespace tools
}  // namespace mass_spring_sim
