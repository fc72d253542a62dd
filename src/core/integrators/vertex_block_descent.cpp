// Vertex block descent (Chen, Kim, Gu, Gao, Lu and Lin, "Vertex Block Descent", ACM TOG 43(4),
// SIGGRAPH 2024) on backward Euler for springs. The step is the minimiser of
//   G(x) = sum_i m_i / (2 h^2) |x_i - y_i|^2 + sum_i c m_i / (2 h) |x_i - u_i|^2 + E(x) + D(x),
// y = u_t + h v_t + h^2 g, u = u_t, E the springs' elastic energy sum k/2 (l - l0)^2 (Eq. 1) and
// D their damping (Eq. 2) as a dissipation potential, d / (2 h) (e . (dx_i - dx_j))^2 with
// dx = x - u_t: its gradient is the damping force at the backward-Euler velocity (x - u_t) / h.
// grad G = 0 is backward Euler with C = cM and Eq. 2 implicit: u_{t+h} = x, v_{t+h} = (x - u_t)/h.
//
// The minimisation: Gauss-Seidel over the nodes, each one a 3x3 Newton step on G with every other
// node held, dx_i = H_i^{-1} f_i, where f_i = -dG/dx_i and
//   H_i = m_i (1/h^2 + c/h) I + sum over its springs of k [e e^T + max(0, 1 - l0/l) (I - e e^T)]
//                                                     + (d/h) e e^T.
// A spring's true Hessian has (1 - l0/l) (I - e e^T) there, negative in compression; clamped at
// zero it stays positive definite, so every node's step is a descent step. The damping's
// Hessian leaves out the turning of e (a Gauss-Newton term). Nodes are swept in index order on
// one thread: deterministic, and on one core the colouring of the paper (which lets a colour's
// nodes be updated in parallel) would change nothing but the order.
//
// Iterations: `vbd_iterations` sweeps per step, from the inertial guess x = y. Unconverged, the
// method is still stable (each sweep lowers G) and dissipative like backward Euler; converged, it
// is backward Euler, first order. docs/trade_study.md measures how many sweeps reach it.
// Cost per sweep: two visits per spring (one from each end), a 3x3 solve per node. A step
// allocates nothing; prepare() lays out each node's springs in one flat list.
#include <algorithm>
#include <cmath>
#include <limits>

#include "mass_spring_sim/core/forces.h"
#include "mass_spring_sim/core/integrator.h"

namespace mass_spring_sim {

namespace {

class VertexBlockDescent final : public Integrator {
 public:
  IntegratorType type() const override { return IntegratorType::kVertexBlockDescent; }
  double stable_omega_dt(double) const override { return std::numeric_limits<double>::infinity(); }

  void prepare(const Model& model, const Springs& springs, const StepParams&, const State&,
               StepScratch& scratch) override {
    const int n = model.node_count();
    // Each node's springs: entry e of node i joins it to node nbr[e] by spring spring[e].
    std::vector<int> start(n + 1, 0);
    for (int s = 0; s < springs.size(); ++s) {
      ++start[springs.i[s] + 1];
      ++start[springs.j[s] + 1];
    }
    for (int i = 0; i < n; ++i) start[i + 1] += start[i];
    std::vector<int> nbr(start[n]), spring(start[n]), fill(start.begin(), start.end() - 1);
    for (int s = 0; s < springs.size(); ++s) {
      nbr[fill[springs.i[s]]] = springs.j[s];
      spring[fill[springs.i[s]]++] = s;
      nbr[fill[springs.j[s]]] = springs.i[s];
      spring[fill[springs.j[s]]++] = s;
    }
    // Greedy colouring in index order: no two nodes of a colour share a spring, so the nodes of
    // a colour are independent within a sweep (a cloth's grid gets four colours, (r%2, c%2)).
    std::vector<int> colour(n, -1);
    int colours = 0;
    std::vector<std::uint8_t> used;
    for (int i = 0; i < n; ++i) {
      used.assign(colours + 1, 0);
      for (int e = start[i]; e < start[i + 1]; ++e)
        if (colour[nbr[e]] >= 0) used[colour[nbr[e]]] = 1;
      int c = 0;
      while (used[c]) ++c;
      colour[i] = c;
      colours = std::max(colours, c + 1);
    }
    // The free nodes colour by colour (index order within one), kLanes to a block; a block
    // holds its nodes' springs entry by entry, lane by lane, padded to its largest count with
    // entries of k = 0 (no force, no stiffness). A colour's last block is padded with lanes on
    // the spare slot n of the sweep's own position arrays.
    dummy_ = n;
    block_node_.clear();
    block_mass_.clear();
    block_start_.assign(1, 0);
    other_.clear();
    stiffness_.clear();
    rest_length_.clear();
    damping_.clear();
    for (int c = 0; c < colours; ++c) {
      std::vector<int> nodes;
      for (int i = 0; i < n; ++i)
        if (colour[i] == c && !scratch.fixed[i]) nodes.push_back(i);
      for (std::size_t b = 0; b < nodes.size(); b += kLanes) {
        int width = 0;
        for (int l = 0; l < kLanes; ++l) {
          const int i = b + l < nodes.size() ? nodes[b + l] : -1;
          block_node_.push_back(i >= 0 ? i : dummy_);
          block_mass_.push_back(i >= 0 ? model.mass[i] : 1.0);
          if (i >= 0) width = std::max(width, start[i + 1] - start[i]);
        }
        for (int e = 0; e < width; ++e) {
          for (int l = 0; l < kLanes; ++l) {
            const int i = b + l < nodes.size() ? nodes[b + l] : -1;
            const bool real = i >= 0 && start[i] + e < start[i + 1];
            const int s = real ? spring[start[i] + e] : -1;
            other_.push_back(real ? nbr[start[i] + e] : dummy_);
            stiffness_.push_back(real ? springs.stiffness[s] : 0.0);
            rest_length_.push_back(real ? springs.rest_length[s] : 0.0);
            damping_.push_back(real ? springs.damping[s] : 0.0);
          }
        }
        block_start_.push_back(static_cast<int>(other_.size()) / kLanes);
      }
    }
    for (Eigen::VectorXd* a : {&px_, &py_, &pz_, &ux_, &uy_, &uz_, &yx_, &yy_, &yz_}) a->setZero(n + 1);
  }

  bool step(const Model& model, const Springs&, const StepParams& p, State& s,
            StepScratch& scratch) override {
    const double h = p.dt_s;
    const double inv_h = 1.0 / h;
    const int n = model.node_count();
    const std::vector<std::uint8_t>& fixed = scratch.fixed;
    s.x_prev = s.x;  // u_t
    // Prescribed nodes sit at their targets during the sweeps (cut ones stay where they are).
    for (int i : scratch.fixed_nodes) {
      if (s.alive[i] && (s.pinned[i] || s.grabbed[i])) s.x.col(i) = s.target.col(i);
    }
    // The sweeps work on their own copies, one array per coordinate (and the spare slot n):
    // positions p, u_t and the inertial target y = u_t + h v_t + h^2 g.
    const Eigen::Vector3d g = p.gravity_m_per_s2;
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d y = fixed[i] ? Eigen::Vector3d(s.x.col(i))
                                         : Eigen::Vector3d(s.x.col(i) + h * s.v.col(i) + (h * h) * g);
      ux_[i] = s.x_prev(0, i);
      uy_[i] = s.x_prev(1, i);
      uz_[i] = s.x_prev(2, i);
      yx_[i] = px_[i] = y.x();  // the inertial guess
      yy_[i] = py_[i] = y.y();
      yz_[i] = pz_[i] = y.z();
    }
    for (int k = 0; k < p.vbd_iterations; ++k) sweep(p, inv_h);
    for (int i = 0; i < n; ++i) {
      if (fixed[i]) continue;
      s.x(0, i) = px_[i];
      s.x(1, i) = py_[i];
      s.x(2, i) = pz_[i];
      s.v.col(i) = (s.x.col(i) - s.x_prev.col(i)) * inv_h;
    }
    apply_prescribed(s, scratch, h);
    s.time_s += h;
    s.step += 1;
    return all_finite(s.x);
  }

 private:
  static constexpr int kLanes = 8;

  // One Gauss-Seidel sweep, colour by colour; the kLanes nodes of a block are independent.
  void sweep(const StepParams& p, double inv_h) {
    const double inv_h2 = inv_h * inv_h, c = p.environment_damping_per_s;
    double* __restrict px = px_.data();
    double* __restrict py = py_.data();
    double* __restrict pz = pz_.data();
    const double* __restrict ux = ux_.data();
    const double* __restrict uy = uy_.data();
    const double* __restrict uz = uz_.data();
    const double* __restrict yx = yx_.data();
    const double* __restrict yy = yy_.data();
    const double* __restrict yz = yz_.data();
    const int* __restrict other = other_.data();
    const double* __restrict stiff = stiffness_.data();
    const double* __restrict rest = rest_length_.data();
    const double* __restrict damp = damping_.data();
    const int blocks = static_cast<int>(block_start_.size()) - 1;
    for (int b = 0; b < blocks; ++b) {
      const int* node = &block_node_[b * kLanes];
      const double* mass = &block_mass_[b * kLanes];
      double xi[kLanes], yi[kLanes], zi[kLanes], dx[kLanes], dy[kLanes], dz[kLanes];
      double f0[kLanes], f1[kLanes], f2[kLanes];
      double h00[kLanes], h11[kLanes], h22[kLanes], h01[kLanes], h02[kLanes], h12[kLanes];
      for (int l = 0; l < kLanes; ++l) {
        const int i = node[l];
        xi[l] = px[i];
        yi[l] = py[i];
        zi[l] = pz[i];
        dx[l] = xi[l] - ux[i];
        dy[l] = yi[l] - uy[i];
        dz[l] = zi[l] - uz[i];
        // -dG/dx_i and d^2 G/dx_i^2 of the inertia and C = cM.
        const double m = mass[l];
        f0[l] = m * inv_h2 * (yx[i] - xi[l]) - m * c * inv_h * dx[l];
        f1[l] = m * inv_h2 * (yy[i] - yi[l]) - m * c * inv_h * dy[l];
        f2[l] = m * inv_h2 * (yz[i] - zi[l]) - m * c * inv_h * dz[l];
        h00[l] = h11[l] = h22[l] = m * (inv_h2 + c * inv_h);
        h01[l] = h02[l] = h12[l] = 0.0;
      }
      for (int e = block_start_[b]; e < block_start_[b + 1]; ++e) {
        const int* o = other + e * kLanes;
        const double* kk = stiff + e * kLanes;
        const double* l0 = rest + e * kLanes;
        const double* dd = damp + e * kLanes;
#pragma GCC ivdep
        for (int l = 0; l < kLanes; ++l) {
          const int j = o[l];
          const double r0 = xi[l] - px[j], r1 = yi[l] - py[j], r2 = zi[l] - pz[j];
          // A spring of no length has no direction: its terms are finite and multiplied by 0.
          const double l2 = std::max(r0 * r0 + r1 * r1 + r2 * r2, kMinSpringLength * kMinSpringLength);
          const double inv_l = 1.0 / std::sqrt(l2);
          const double e0 = r0 * inv_l, e1 = r1 * inv_l, e2 = r2 * inv_l;
          const double k = kk[l];
          const double stretch = 1.0 - l0[l] * inv_l;  // (l - l0) / l
          const double geometric = std::max(0.0, stretch);
          // Eq. 2 at the backward-Euler velocity: -(d/h) (e . (dx_i - dx_j)) e.
          const double dh = dd[l] * inv_h;
          const double rel = e0 * (dx[l] - (px[j] - ux[j])) + e1 * (dy[l] - (py[j] - uy[j])) +
                             e2 * (dz[l] - (pz[j] - uz[j]));
          // Eq. 1 on node i, -k (l - l0) e, and the damping force.
          const double along = k * stretch * l2 * inv_l + dh * rel;  // along -e
          f0[l] -= along * e0;
          f1[l] -= along * e1;
          f2[l] -= along * e2;
          // k [e e^T + geometric (I - e e^T)] + (d/h) e e^T.
          const double iso = k * geometric, ee = k - iso + dh;
          h00[l] += iso + ee * e0 * e0;
          h11[l] += iso + ee * e1 * e1;
          h22[l] += iso + ee * e2 * e2;
          h01[l] += ee * e0 * e1;
          h02[l] += ee * e0 * e2;
          h12[l] += ee * e1 * e2;
        }
      }
#pragma GCC ivdep
      for (int l = 0; l < kLanes; ++l) {
        // x_i + H^{-1} f by the adjugate (H symmetric positive definite: det >= a^3 > 0).
        const double c00 = h11[l] * h22[l] - h12[l] * h12[l];
        const double c01 = h02[l] * h12[l] - h01[l] * h22[l];
        const double c02 = h01[l] * h12[l] - h02[l] * h11[l];
        const double c11 = h00[l] * h22[l] - h02[l] * h02[l];
        const double c12 = h01[l] * h02[l] - h00[l] * h12[l];
        const double c22 = h00[l] * h11[l] - h01[l] * h01[l];
        const double inv_det = 1.0 / (h00[l] * c00 + h01[l] * c01 + h02[l] * c02);
        const int i = node[l];
        px[i] = xi[l] + (c00 * f0[l] + c01 * f1[l] + c02 * f2[l]) * inv_det;
        py[i] = yi[l] + (c01 * f0[l] + c11 * f1[l] + c12 * f2[l]) * inv_det;
        pz[i] = zi[l] + (c02 * f0[l] + c12 * f1[l] + c22 * f2[l]) * inv_det;
      }
    }
  }

  int dummy_ = 0;                    // the spare slot n of the sweep's arrays
  std::vector<int> block_node_;      // shape blocks x kLanes: the block's nodes (or dummy_)
  std::vector<double> block_mass_;   // shape blocks x kLanes [kg]
  std::vector<int> block_start_;     // shape blocks + 1: block b's entries [start[b], start[b+1])
  // Per entry and lane (shape entries x kLanes): the other node, k [N/m], l0 [m], d [N s/m].
  std::vector<int> other_;
  std::vector<double> stiffness_, rest_length_, damping_;
  // Shape N + 1 each [m]: positions, u_t, the inertial target.
  Eigen::VectorXd px_, py_, pz_, ux_, uy_, uz_, yx_, yy_, yz_;
};

}  // namespace

std::unique_ptr<Integrator> make_vertex_block_descent() {
  return std::make_unique<VertexBlockDescent>();
}

}  // namespace mass_spring_sim
