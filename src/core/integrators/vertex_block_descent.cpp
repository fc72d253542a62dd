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
// Hessian leaves out the turning of e (a Gauss-Newton term).
//
// Order: the nodes are coloured so that no spring joins two nodes of a colour (greedy, in index
// order), and swept colour by colour, eight nodes of a colour at a time in vector lanes: within
// a colour the updates are independent, so the result does not depend on how a colour is cut
// into blocks or how many lanes a block has.
// `vbd_iterations` sweeps per step, from the inertial guess (with the multigrid, from the
// velocity's smooth part: see step()). Unconverged the method stays
// stable (each node's step lowers G) and more dissipative than backward Euler; converged it is
// backward Euler, first order. The sweeps alone converge slower and slower as the step grows
// against the body's slow stretching modes (a sweep moves them by about one node); with
// `vbd_multigrid` (the default) each sweep is preceded by a coarse-grid correction of the
// residual, smoothed-aggregation multigrid on A = M (1/h^2 + c/h) + L(k + d/h) (multigrid.h),
// which takes those modes: bench/vbd_convergence.cpp and docs/large_step.md measure both.
// A step allocates nothing; prepare() lays the blocks out and builds the multigrid.
//
// The same solver gives `bdf2`, the second-order backward differentiation formula,
//   (3 u_{t+h} - 4 u_t + u_{t-h}) / (2h) = v_{t+h},  M (3 v_{t+h} - 4 v_t + v_{t-h}) / (2h) = f,
// which is backward Euler's problem above with the step he = 2h/3 from u^ = (4 u_t - u_{t-h})/3
// with velocity v^ = (4 v_t - v_{t-h})/3: G with y = u^ + he v^ + he^2 g and u = u^, and then
// v_{t+h} = (x - u^) / he. Second order (converged), A-stable; it damps the top modes like
// backward Euler but the slow ones far less (docs/large_step.md measures the swing).
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <utility>

#include "mass_spring_sim/core/forces.h"
#include "mass_spring_sim/core/integrator.h"
#include "multigrid.h"

namespace mass_spring_sim {

namespace {

class VertexBlockDescent final : public Integrator {
 public:
  explicit VertexBlockDescent(bool bdf2) : bdf2_(bdf2) {}
  IntegratorType type() const override {
    return bdf2_ ? IntegratorType::kBdf2 : IntegratorType::kVertexBlockDescent;
  }
  double stable_omega_dt(double) const override { return std::numeric_limits<double>::infinity(); }

  void prepare(const Model& model, const Springs& springs, const StepParams& params,
               const State& state, StepScratch& scratch) override {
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
    // The sweeps' arrays hold the nodes colour by colour (index order within one): node i sits
    // at slot_[i]. A cloth row's nodes of one colour, every other node, are then consecutive,
    // and so are their neighbours of each other colour: a block's loads are contiguous.
    slot_.assign(n, 0);
    node_of_slot_.assign(n, 0);
    {
      int next = 0;
      for (int c = 0; c < colours; ++c) {
        for (int i = 0; i < n; ++i) {
          if (colour[i] != c) continue;
          slot_[i] = next;
          node_of_slot_[next++] = i;
        }
      }
    }
    // The incidence by slot: entry e of slot q joins it to slot nbr[e] by spring spring[e].
    {
      std::vector<int> by_start(n + 1, 0), by_nbr(start[n]), by_spring(start[n]);
      for (int q = 0; q < n; ++q) {
        const int i = node_of_slot_[q];
        by_start[q + 1] = by_start[q] + (start[i + 1] - start[i]);
        for (int e = start[i]; e < start[i + 1]; ++e) {
          by_nbr[by_start[q] + e - start[i]] = slot_[nbr[e]];
          by_spring[by_start[q] + e - start[i]] = spring[e];
        }
      }
      start.swap(by_start);
      nbr.swap(by_nbr);
      spring.swap(by_spring);
    }
    // The slots colour by colour, kLanes to a block; prescribed nodes take their lane with a
    // free flag of 0 (their update is not applied), so that a cloth's blocks keep their place in
    // the grid. A block whose lanes are slots q0, q0 + 1, ..., q0 + kLanes - 1 and whose springs
    // go to the same offsets o from each lane (a cloth's row: q0 + o + l, all inside the arrays)
    // is contiguous: its entries are its offsets, and a lane without a spring at an offset gets
    // k = 0 there. Any other block lists each lane's springs entry by entry, padded to its
    // largest count with k = 0 entries on the spare slot n of the sweep's own arrays, which also
    // pads a colour's last block.
    dummy_ = n;
    block_node_.clear();
    block_mass_.clear();
    block_free_.clear();
    block_contiguous_.clear();
    block_start_.assign(1, 0);
    entry_offset_.clear();
    other_.clear();
    stiffness_.clear();
    rest_length_.clear();
    damping_.clear();
    auto add_entry = [&](int offset, const int* others, const int* springs_of_lane) {
      entry_offset_.push_back(offset);
      for (int l = 0; l < kLanes; ++l) {
        const int sp = springs_of_lane[l];
        other_.push_back(others[l]);
        stiffness_.push_back(sp >= 0 ? springs.stiffness[sp] : 0.0);
        rest_length_.push_back(sp >= 0 ? springs.rest_length[sp] : 0.0);
        damping_.push_back(sp >= 0 ? springs.damping[sp] : 0.0);
      }
    };
    for (int c = 0; c < colours; ++c) {
      std::vector<int> nodes;
      for (int i = 0; i < n; ++i)
        if (colour[i] == c) nodes.push_back(slot_[i]);
      for (std::size_t b = 0; b < nodes.size(); b += kLanes) {
        int lane_node[kLanes];
        bool contiguous = b + kLanes <= nodes.size();
        for (int l = 0; l < kLanes; ++l) {
          const int i = b + l < nodes.size() ? nodes[b + l] : dummy_;
          lane_node[l] = i;
          block_node_.push_back(i);
          block_mass_.push_back(i < n ? model.mass[node_of_slot_[i]] : 1.0);
          block_free_.push_back(i < n && !scratch.fixed[node_of_slot_[i]] ? 1.0 : 0.0);
          if (contiguous && i != lane_node[0] + l) contiguous = false;
        }
        // The offsets of the lanes' springs, each at most once per lane.
        std::vector<int> offsets;
        for (int l = 0; contiguous && l < kLanes; ++l) {
          std::vector<int> own;
          for (int e = start[lane_node[l]]; e < start[lane_node[l] + 1]; ++e)
            own.push_back(nbr[e] - lane_node[l]);
          std::sort(own.begin(), own.end());
          if (std::adjacent_find(own.begin(), own.end()) != own.end()) contiguous = false;
          offsets.insert(offsets.end(), own.begin(), own.end());
        }
        std::sort(offsets.begin(), offsets.end());
        offsets.erase(std::unique(offsets.begin(), offsets.end()), offsets.end());
        for (int o : offsets)
          if (lane_node[0] + o < 0 || lane_node[kLanes - 1] + o >= n) contiguous = false;
        block_contiguous_.push_back(contiguous ? 1 : 0);
        if (contiguous) {
          for (int o : offsets) {
            int others[kLanes], lane_spring[kLanes];
            for (int l = 0; l < kLanes; ++l) {
              others[l] = lane_node[l] + o;
              lane_spring[l] = -1;
              for (int e = start[lane_node[l]]; e < start[lane_node[l] + 1]; ++e)
                if (nbr[e] == others[l]) lane_spring[l] = spring[e];
            }
            add_entry(o, others, lane_spring);
          }
        } else {
          int width = 0;
          for (int l = 0; l < kLanes; ++l)
            if (lane_node[l] < n)
              width = std::max(width, start[lane_node[l] + 1] - start[lane_node[l]]);
          for (int e = 0; e < width; ++e) {
            int others[kLanes], lane_spring[kLanes];
            for (int l = 0; l < kLanes; ++l) {
              const int i = lane_node[l];
              const bool real = i < n && start[i] + e < start[i + 1];
              others[l] = real ? nbr[start[i] + e] : dummy_;
              lane_spring[l] = real ? spring[start[i] + e] : -1;
            }
            add_entry(0, others, lane_spring);
          }
        }
        block_start_.push_back(static_cast<int>(entry_offset_.size()));
      }
    }
    for (Eigen::VectorXd* a : {&px_, &py_, &pz_, &ux_, &uy_, &uz_, &yx_, &yy_, &yz_})
      a->setZero(n + 1);
    if (v_prev_.cols() != n) v_prev_ = state.v;
    prepare_multigrid(model, springs, params, scratch);
  }

  // Called when the world switches to the method or changes the step: no last acceleration
  // yet. BDF2 needs u_{t-h} and v_{t-h} to second order (a first-order start would leave the
  // whole run first order): from the acceleration a_t, u_t - h v_t + h^2/2 a_t and v_t - h a_t.
  void restart(const Model& model, const Springs& springs, const StepParams& p, State& state,
               StepScratch& scratch) override {
    v_prev_ = state.v;
    if (!bdf2_) return;
    Matrix3Xd a(3, state.x.cols());
    accelerations(model, springs, p, state.x, state.v, scratch, a);
    state.x_prev = state.x - p.dt_s * state.v + (0.5 * p.dt_s * p.dt_s) * a;
    v_prev_ = state.v - p.dt_s * a;
  }
  // v_{t-h}, for the start of the next step's sweeps.
  std::vector<Matrix3Xd> carried() const override { return {v_prev_}; }
  void set_carried(const std::vector<Matrix3Xd>& fields) override {
    v_prev_ = fields.at(0);
  }

  bool step(const Model& model, const Springs&, const StepParams& p, State& s,
            StepScratch& scratch) override {
    const double h = p.dt_s;
    // BDF2 is backward Euler's problem with the step 2h/3 from u^ = (4 u_t - u_{t-h}) / 3 with
    // velocity v^ = (4 v_t - v_{t-h}) / 3 (see the file's head).
    const double he = bdf2_ ? 2.0 * h / 3.0 : h;
    const double inv_h = 1.0 / h, inv_he = 1.0 / he;
    const int n = model.node_count();
    const std::vector<std::uint8_t>& fixed = scratch.fixed;
    // The sweeps work on their own copies, one array per coordinate (and the spare slot n):
    // positions p, u (u_t; BDF2: u^) and the inertial target y = u + he v + he^2 g. The sweeps
    // start from u + he v + he^2 a~ with a~ the part of gravity the node's last acceleration
    // (v_t - v_{t-h}) / h took along it, clamped to [0, 1] of g (the paper's adaptive start): a
    // node held up by its springs does not start a free fall that few sweeps would not undo.
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d u =
          bdf2_ ? Eigen::Vector3d((4.0 * s.x.col(i) - s.x_prev.col(i)) / 3.0)
                : Eigen::Vector3d(s.x.col(i));
      const int q = slot_[i];
      ux_[q] = u.x();
      uy_[q] = u.y();
      uz_[q] = u.z();
    }
    s.x_prev = s.x;  // u_t
    // Prescribed nodes sit at their targets during the sweeps (cut ones stay where they are).
    for (int i : scratch.fixed_nodes) {
      if (s.alive[i] && (s.pinned[i] || s.grabbed[i])) s.x.col(i) = s.target.col(i);
    }
    const Eigen::Vector3d g = p.gravity_m_per_s2;
    const double g2 = g.squaredNorm();
    // The velocity the step starts from: v_t (BDF2: v^).
    auto start_of = [&](int i) {
      return bdf2_ ? Eigen::Vector3d((4.0 * s.v.col(i) - v_prev_.col(i)) / 3.0)
                   : Eigen::Vector3d(s.v.col(i));
    };
    // With the multigrid, the iterations start from the velocity's smooth part
    // (AggregationMultigrid::smooth_part): a rough motion that the start carried into every
    // step, a few iterations did not take out (docs/large_step.md: a ripple along a slack edge
    // that kept running at 1.5 m/s), and BDF2's recurrence fed it into the next two steps. The
    // inertial target y keeps the whole velocity.
    if (multigrid_on_) {
      for (std::size_t k = 0; k < free_nodes_.size(); ++k)
        start_velocity_.row(k) = start_of(free_nodes_[k]).transpose();
      multigrid_.smooth_part(start_velocity_, smooth_velocity_);
    }
    for (int i = 0; i < n; ++i) {
      const int q = slot_[i];
      if (fixed[i]) {
        yx_[q] = px_[q] = s.x(0, i);
        yy_[q] = py_[q] = s.x(1, i);
        yz_[q] = pz_[q] = s.x(2, i);
        continue;
      }
      const Eigen::Vector3d v = start_of(i);
      const Eigen::Vector3d y = Eigen::Vector3d(ux_[q], uy_[q], uz_[q]) + he * v + (he * he) * g;
      const Eigen::Vector3d v_start =
          multigrid_on_ ? Eigen::Vector3d(smooth_velocity_.row(compact_[i]).transpose()) : v;
      const Eigen::Vector3d drift = Eigen::Vector3d(ux_[q], uy_[q], uz_[q]) + he * v_start;
      const double along =
          g2 > 0.0 ? std::clamp((s.v.col(i) - v_prev_.col(i)).dot(g) * inv_h / g2, 0.0, 1.0)
                   : 0.0;
      const Eigen::Vector3d start = drift + (he * he * along) * g;
      yx_[q] = y.x();
      yy_[q] = y.y();
      yz_[q] = y.z();
      px_[q] = start.x();
      py_[q] = start.y();
      pz_[q] = start.z();
    }
    v_prev_ = s.v;
    for (int k = 0; k < p.vbd_iterations; ++k) {
      if (multigrid_on_) correct(model, p, inv_he);
      sweep(p, inv_he);
    }
    for (int i = 0; i < n; ++i) {
      if (fixed[i]) continue;
      const int q = slot_[i];
      s.x(0, i) = px_[q];
      s.x(1, i) = py_[q];
      s.x(2, i) = pz_[q];
      s.v(0, i) = (px_[q] - ux_[q]) * inv_he;
      s.v(1, i) = (py_[q] - uy_[q]) * inv_he;
      s.v(2, i) = (pz_[q] - uz_[q]) * inv_he;
    }
    apply_prescribed(s, scratch, h);
    s.time_s += h;
    s.step += 1;
    return all_finite(s.x);
  }

 private:
  static constexpr int kLanes = 8;

  // The multigrid of A = M (1/h^2 + c/h) + L(k + d/h) over the free nodes (multigrid.h), when the
  // scene asks for it.
  void prepare_multigrid(const Model& model, const Springs& springs, const StepParams& p,
                         const StepScratch& scratch) {
    multigrid_on_ = p.vbd_multigrid;
    if (!multigrid_on_) return;
    const int n = model.node_count();
    const double h = bdf2_ ? 2.0 * p.dt_s / 3.0 : p.dt_s;  // the step of the energy (step())
    FreeNodeSystem sys = free_node_system(model, springs, scratch.fixed, h,
                                          p.environment_damping_per_s, 1.0 / h);
    compact_ = std::move(sys.compact);
    free_nodes_ = std::move(sys.free_nodes);
    const int nf = static_cast<int>(free_nodes_.size());
    const AggregationMultigrid::Sparse a = sys.a;
    // The springs as runs (a + t, a + t + o), t < length, a < a + o: sorted by offset, then by
    // the lower node; a cloth's springs make one run per row and family, a mesh's mostly short.
    std::vector<std::array<int, 3>> order;  // offset, lower node, spring
    order.reserve(springs.size());
    for (int sp = 0; sp < springs.size(); ++sp) {
      const int lo = std::min(slot_[springs.i[sp]], slot_[springs.j[sp]]);
      const int hi = std::max(slot_[springs.i[sp]], slot_[springs.j[sp]]);
      order.push_back({hi - lo, lo, sp});
    }
    std::sort(order.begin(), order.end());
    runs_.clear();
    run_stiffness_.clear();
    run_rest_length_.clear();
    run_damping_.clear();
    for (std::size_t q = 0; q < order.size(); ++q) {
      const auto [offset, lo, sp] = order[q];
      Run* last = runs_.empty() ? nullptr : &runs_.back();
      if (last == nullptr || last->offset != offset || last->first_node + last->length != lo) {
        runs_.push_back(Run{lo, offset, 0, static_cast<int>(q)});
        last = &runs_.back();
      }
      ++last->length;
      run_stiffness_.push_back(springs.stiffness[sp]);
      run_rest_length_.push_back(springs.rest_length[sp]);
      run_damping_.push_back(springs.damping[sp]);
    }
    for (Eigen::VectorXd* r : {&rx_, &ry_, &rz_}) r->setZero(n + 1);
    mass_slot_.assign(n + 1, 0.0);
    for (int i = 0; i < n; ++i) mass_slot_[slot_[i]] = model.mass[i];
    free_slot_.resize(nf);
    for (int q = 0; q < nf; ++q) free_slot_[q] = slot_[free_nodes_[q]];
    if (nf > 0) multigrid_.build(a);
    residual_.setZero(nf, 3);
    correction_.setZero(nf, 3);
    start_velocity_.setZero(nf, 3);
    smooth_velocity_.setZero(nf, 3);
    multigrid_on_ = nf > 0 && multigrid_.levels() > 1;
  }

  // The coarse-grid correction: the residual -dG/dx (as in block()) at every node, restricted to
  // the free nodes, solved on the coarse levels, prolonged and added. The springs' part runs over
  // the runs of springs (a + t, a + t + o) laid out by prepare_multigrid: within a run the
  // forces are computed for kChunk springs at once and added to the a ends, then to the b ends,
  // so that each loop writes distinct nodes (and vectorises).
  void correct(const Model& model, const StepParams& p, double inv_h) {
    const double inv_h2 = inv_h * inv_h, c = p.environment_damping_per_s;
    const int n = model.node_count();
    const double* __restrict px = px_.data();
    const double* __restrict py = py_.data();
    const double* __restrict pz = pz_.data();
    const double* __restrict ux = ux_.data();
    const double* __restrict uy = uy_.data();
    const double* __restrict uz = uz_.data();
    double* __restrict rx = rx_.data();
    double* __restrict ry = ry_.data();
    double* __restrict rz = rz_.data();
    const double* __restrict mass = mass_slot_.data();
    for (int i = 0; i < n; ++i) {
      const double a = mass[i] * inv_h2, b = mass[i] * c * inv_h;
      rx[i] = a * (yx_[i] - px[i]) - b * (px[i] - ux[i]);
      ry[i] = a * (yy_[i] - py[i]) - b * (py[i] - uy[i]);
      rz[i] = a * (yz_[i] - pz[i]) - b * (pz[i] - uz[i]);
    }
    double fx[kChunk], fy[kChunk], fz[kChunk];
    for (const Run& run : runs_) {
      for (int t0 = 0; t0 < run.length; t0 += kChunk) {
        const int len = std::min(kChunk, run.length - t0);
        const int a0 = run.first_node + t0, b0 = a0 + run.offset;
        const double* __restrict kk = &run_stiffness_[run.first_spring + t0];
        const double* __restrict l0 = &run_rest_length_[run.first_spring + t0];
        const double* __restrict dd = &run_damping_[run.first_spring + t0];
        for (int t = 0; t < len; ++t) {
          const int a = a0 + t, b = b0 + t;
          const double r0 = px[a] - px[b], r1 = py[a] - py[b], r2 = pz[a] - pz[b];
          const double l2 =
              std::max(r0 * r0 + r1 * r1 + r2 * r2, kMinSpringLength * kMinSpringLength);
          const double inv_l = 1.0 / std::sqrt(l2);
          const double e0 = r0 * inv_l, e1 = r1 * inv_l, e2 = r2 * inv_l;
          const double rel = e0 * ((px[a] - ux[a]) - (px[b] - ux[b])) +
                             e1 * ((py[a] - uy[a]) - (py[b] - uy[b])) +
                             e2 * ((pz[a] - uz[a]) - (pz[b] - uz[b]));
          const double along = kk[t] * (l2 * inv_l - l0[t]) + dd[t] * inv_h * rel;
          fx[t] = along * e0;
          fy[t] = along * e1;
          fz[t] = along * e2;
        }
        for (int t = 0; t < len; ++t) {
          rx[a0 + t] -= fx[t];
          ry[a0 + t] -= fy[t];
          rz[a0 + t] -= fz[t];
        }
        for (int t = 0; t < len; ++t) {
          rx[b0 + t] += fx[t];
          ry[b0 + t] += fy[t];
          rz[b0 + t] += fz[t];
        }
      }
    }
    const int nf = static_cast<int>(free_nodes_.size());
    for (int q = 0; q < nf; ++q) {
      const int i = free_slot_[q];
      residual_(q, 0) = rx[i];
      residual_(q, 1) = ry[i];
      residual_(q, 2) = rz[i];
    }
    multigrid_.coarse_correction(residual_, correction_);
    for (int q = 0; q < nf; ++q) {
      const int i = free_slot_[q];
      px_[i] += correction_(q, 0);
      py_[i] += correction_(q, 1);
      pz_[i] += correction_(q, 2);
    }
  }

  // One Gauss-Seidel sweep, colour by colour; the kLanes nodes of a block are independent.
  void sweep(const StepParams& p, double inv_h) {
    const int blocks = static_cast<int>(block_start_.size()) - 1;
    for (int b = 0; b < blocks; ++b) {
      if (block_contiguous_[b]) {
        block<true>(p, inv_h, b);
      } else {
        block<false>(p, inv_h, b);
      }
    }
  }

  // The Newton steps of block b's nodes (Contiguous: slots i0 + l, springs to i0 + o + l, so
  // that the compiler loads them as contiguous vectors instead of gathering).
  template <bool Contiguous>
  void block(const StepParams& p, double inv_h, int b) {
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
    const int* node = &block_node_[b * kLanes];
    const int i0 = node[0];
    const double* mass = &block_mass_[b * kLanes];
    const double* free = &block_free_[b * kLanes];
    double xi[kLanes], yi[kLanes], zi[kLanes], dx[kLanes], dy[kLanes], dz[kLanes];
    double f0[kLanes], f1[kLanes], f2[kLanes];
    double h00[kLanes], h11[kLanes], h22[kLanes], h01[kLanes], h02[kLanes], h12[kLanes];
    for (int l = 0; l < kLanes; ++l) {
      const int i = Contiguous ? i0 + l : node[l];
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
      const int* __restrict o = &other_[e * kLanes];
      const int off = entry_offset_[e];
      const double* __restrict kk = &stiffness_[e * kLanes];
      const double* __restrict l0 = &rest_length_[e * kLanes];
      const double* __restrict dd = &damping_[e * kLanes];
#pragma GCC ivdep
      for (int l = 0; l < kLanes; ++l) {
        const int j = Contiguous ? i0 + off + l : o[l];
        const double r0 = xi[l] - px[j], r1 = yi[l] - py[j], r2 = zi[l] - pz[j];
        // A spring of no length has no direction: its terms stay finite and k = 0 entries
        // (padding) add exactly nothing.
        const double l2 =
            std::max(r0 * r0 + r1 * r1 + r2 * r2, kMinSpringLength * kMinSpringLength);
        const double inv_l = 1.0 / std::sqrt(l2);
        const double e0 = r0 * inv_l, e1 = r1 * inv_l, e2 = r2 * inv_l;
        const double k = kk[l];
        const double stretch = 1.0 - l0[l] * inv_l;  // (l - l0) / l
        const double geometric = std::max(0.0, stretch);
        // Eq. 2 at the backward-Euler velocity: -(d/h) (e . (dx_i - dx_j)) e.
        const double dh = dd[l] * inv_h;
        const double rel = e0 * (dx[l] - (px[j] - ux[j])) + e1 * (dy[l] - (py[j] - uy[j])) +
                           e2 * (dz[l] - (pz[j] - uz[j]));
        // Eq. 1 on node i, -k (l - l0) e, and the damping force, both along -e.
        const double along = k * stretch * l2 * inv_l + dh * rel;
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
      // x_i + H^{-1} f by the adjugate (H symmetric positive definite: det >= a^3 > 0), on
      // free nodes only.
      const double c00 = h11[l] * h22[l] - h12[l] * h12[l];
      const double c01 = h02[l] * h12[l] - h01[l] * h22[l];
      const double c02 = h01[l] * h12[l] - h02[l] * h11[l];
      const double c11 = h00[l] * h22[l] - h02[l] * h02[l];
      const double c12 = h01[l] * h02[l] - h00[l] * h12[l];
      const double c22 = h00[l] * h11[l] - h01[l] * h01[l];
      const double scale = free[l] / (h00[l] * c00 + h01[l] * c01 + h02[l] * c02);
      const int i = Contiguous ? i0 + l : node[l];
      px[i] = xi[l] + (c00 * f0[l] + c01 * f1[l] + c02 * f2[l]) * scale;
      py[i] = yi[l] + (c01 * f0[l] + c11 * f1[l] + c12 * f2[l]) * scale;
      pz[i] = zi[l] + (c02 * f0[l] + c12 * f1[l] + c22 * f2[l]) * scale;
    }
  }

  int dummy_ = 0;                    // the spare slot n of the sweep's arrays
  std::vector<int> slot_;            // shape N: node i's slot in the sweep's arrays
  std::vector<int> node_of_slot_;    // shape N: the node at each slot
  std::vector<int> block_node_;      // shape blocks x kLanes: the block's nodes (or dummy_)
  std::vector<double> block_mass_;   // shape blocks x kLanes [kg]
  std::vector<double> block_free_;   // shape blocks x kLanes: 1 free, 0 prescribed or padding
  std::vector<std::uint8_t> block_contiguous_;  // shape blocks
  std::vector<int> block_start_;     // shape blocks + 1: block b's entries [start[b], start[b+1])
  std::vector<int> entry_offset_;    // shape entries: a contiguous block's offset o
  // Per entry and lane (shape entries x kLanes): the other node, k [N/m], l0 [m], d [N s/m].
  std::vector<int> other_;
  std::vector<double> stiffness_, rest_length_, damping_;
  // Shape N + 1 each [m]: positions, u_t, the inertial target.
  Eigen::VectorXd px_, py_, pz_, ux_, uy_, uz_, yx_, yy_, yz_;
  Matrix3Xd v_prev_;  // v_{t-h} [m/s], 3 x N: carried from step to step
  const bool bdf2_;          // BDF2 rather than backward Euler
  bool multigrid_on_ = false;
  static constexpr int kChunk = 64;
  struct Run {  // springs (first_node + t, first_node + t + offset), t < length
    int first_node, offset, length;
    int first_spring;  // their parameters at run_*_[first_spring + t]
  };
  std::vector<Run> runs_;
  std::vector<double> run_stiffness_, run_rest_length_, run_damping_;
  Eigen::VectorXd rx_, ry_, rz_;  // shape N + 1: -dG/dx at every node [N]
  std::vector<int> compact_;     // shape N: index among the free nodes, or -1
  std::vector<int> free_nodes_;  // shape N_free
  std::vector<int> free_slot_;   // shape N_free: their slots
  std::vector<double> mass_slot_;  // shape N + 1: m by slot [kg]
  AggregationMultigrid multigrid_;
  AggregationMultigrid::Rows3 residual_, correction_;  // N_free x 3 [N], [m]
  AggregationMultigrid::Rows3 start_velocity_, smooth_velocity_;  // N_free x 3 [m/s]
};

}  // namespace

std::unique_ptr<Integrator> make_vertex_block_descent() {
  return std::make_unique<VertexBlockDescent>(false);
}

std::unique_ptr<Integrator> make_bdf2() { return std::make_unique<VertexBlockDescent>(true); }

}  // namespace mass_spring_sim
