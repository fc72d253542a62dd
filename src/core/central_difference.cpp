#include "central_difference.h"

#include <algorithm>
#include <cmath>

#include "mass_spring_sim/core/forces.h"
#include "fast_path/grid_kernel.h"
#include "fast_path/lattice_kernel.h"
#include "fast_path/line_vector.h"
#include "fast_path/thread_choice.h"

namespace mass_spring_sim {

bool central_difference_step(const Model& model, const Springs& active_springs,
                             const StepParams& params, State& state, StepScratch& scratch) {
  const double dt = params.dt_s;
  const double inv_dt = 1.0 / dt;
  // Pass 1: the force of every spring (Eqs. 1-2), independent of each other.
  spring_forces_per_spring(active_springs, state.x, state.x_prev, inv_dt, params.spring_damping,
                           params.threads, scratch.spring_force);

  // Pass 2, per node: gather its springs' forces, then Eq. 11 per degree of freedom:
  //   u_{t+dt} = [dt^2 a_t + 2 u_t - (1 - c dt/2) u_{t-dt}] / (1 + c dt/2),
  //   a_t = g + f_t / m   (f_t: sum of spring forces on the node, f_ext - f_int without C)
  // and the reported velocity v_{t+dt} = (3 u_{t+dt} - 4 u_t + u_{t-dt}) / (2 dt).
  const double half_c_dt = 0.5 * params.environment_damping_per_s * dt;
  const double inv_denominator = 1.0 / (1.0 + half_c_dt);
  const double prev_factor = 1.0 - half_c_dt;
  const double dt2 = dt * dt;
  const double half_inv_dt = 0.5 * inv_dt;
  const int n_nodes = model.node_count();
  const double* __restrict inv_m = model.inv_mass.data();
  const double* __restrict F = scratch.spring_force.data();
  const int* __restrict offsets = scratch.incidence.offsets.data();
  const int* __restrict ends = scratch.incidence.end.data();
  double* __restrict x = state.x.data();
  double* __restrict xp = state.x_prev.data();
  double* __restrict v = state.v.data();
  const double gx = params.gravity_m_per_s2.x(), gy = params.gravity_m_per_s2.y(),
               gz = params.gravity_m_per_s2.z();
  // Each node reads only its own springs' forces and writes only itself: chunks of nodes run
  // on separate threads with no conflict, and the sums are the same on any thread count.
  auto update = [&](int begin, int end) {
    double checksum = 0.0;
    for (int n = begin; n < end; ++n) {
      double fx = 0.0, fy = 0.0, fz = 0.0;
      for (int e = offsets[n]; e < offsets[n + 1]; ++e) {
        const double* __restrict fs = F + 3 * SpringIncidence::spring(ends[e]);
        const double sg = SpringIncidence::sign(ends[e]);
        fx += sg * fs[0];
        fy += sg * fs[1];
        fz += sg * fs[2];
      }
      const double a[3] = {gx + fx * inv_m[n], gy + fy * inv_m[n], gz + fz * inv_m[n]};
      for (int c = 0; c < 3; ++c) {
        const int k = 3 * n + c;
        const double x_now = x[k];
        const double x_old = xp[k];
        const double x_new = (dt2 * a[c] + 2.0 * x_now - prev_factor * x_old) * inv_denominator;
        v[k] = (3.0 * x_new - 4.0 * x_now + x_old) * half_inv_dt;
        xp[k] = x_now;
        x[k] = x_new;
        checksum += x_new;
      }
    }
    return checksum;
  };
  bool finite = true;
  if (params.threads <= 1) {
    finite = std::isfinite(update(0, n_nodes));
  } else {
    double partial[kMaxThreads] = {0.0};
    for_each_chunk(params.threads, n_nodes,
                   [&](int chunk, int begin, int end) { partial[chunk] = update(begin, end); });
    for (double p : partial) finite = finite && std::isfinite(p);
  }
  apply_prescribed(state, scratch, dt);
  state.time_s += dt;
  state.step += 1;
  return finite;
}

void central_difference_start(const Model& model, const Springs& active_springs,
                              const StepParams& params, State& state, StepScratch& scratch) {
  const double dt = params.dt_s;
  // With x_prev = u_0 - dt u'_0 the lagged damping velocity of the force loop is u'_0.
  state.x_prev = state.x - dt * state.v;
  scratch.force.setZero();
  add_spring_forces(active_springs, state.x, state.x_prev, 1.0 / dt, params.spring_damping,
                    scratch.force);
  // Eq. 3 at t = 0: u''_0 = g + f_0 / m - c u'_0; Eq. 6: u_{-dt} = u_0 - dt u'_0 + dt^2/2 u''_0.
  for (int n = 0; n < model.node_count(); ++n) {
    const Eigen::Vector3d a = params.gravity_m_per_s2 + scratch.force.col(n) * model.inv_mass[n] -
                              params.environment_damping_per_s * state.v.col(n);
    state.x_prev.col(n) += 0.5 * dt * dt * a;
  }
  for (int n : scratch.fixed_nodes) {
    // Prescribed nodes keep their own motion: u_{-dt} = u_0 - dt u'_0 (zero for a still pin).
    state.x_prev.col(n) = state.x.col(n) - dt * state.v.col(n);
  }
}


namespace {

class CentralDifference final : public Integrator {
 public:
  IntegratorType type() const override { return IntegratorType::kCentralDifference; }
  // Lagged spring damping: omega dt <= 2 (sqrt(1 + xi^2) - xi) (Eq. 9 with the correction).
  double stable_omega_dt(double xi) const override {
    return 2.0 * (std::sqrt(1.0 + xi * xi) - xi);
  }
  // The grid fast path when the scene allows it (cloths, grid_kernel.h), else the lattice fast
  // path (cubes, lattice_kernel.h), else the general gather path with its per-spring force
  // buffer.
  void prepare(const Model& model, const Springs& springs, const StepParams& params,
               const State&, StepScratch& scratch) override {
    lattice_.clear();
    scratch.fast_path =
        params.fast_path && (grid_.build(model, springs) || lattice_.build(model, springs));
    scratch.lattice_path = lattice_.active();
    if (scratch.fast_path) {
      if (grid_.active()) grid_.make_blocks(params.threads);
      if (lattice_.active()) lattice_.make_blocks(params.threads);
      scratch.spring_force.resize(3, 0);
    } else {
      grid_.clear();
      if (scratch.spring_force.cols() < springs.size()) {
        scratch.spring_force.resize(3, springs.size());
      }
    }
  }
  void restart(const Model& model, const Springs& springs, const StepParams& params,
               State& state, StepScratch& scratch) override {
    central_difference_start(model, springs, params, state, scratch);
  }
  bool step(const Model& model, const Springs& springs, const StepParams& params, State& state,
            StepScratch& scratch) override {
    if (!scratch.fast_path) return general_step(model, springs, params, state, scratch);
    return step_n(model, springs, params, state, scratch, 1) == 1;
  }
  // On either fast path the batch is one phase of its team (GridKernel::step_n,
  // LatticeKernel::step_n), each thread putting the prescribed nodes of its rows or planes at
  // their targets after each step.
  int step_n(const Model& model, const Springs& springs, const StepParams& params, State& state,
             StepScratch& scratch, int steps) override {
    if (!scratch.fast_path) {
      return Integrator::step_n(model, springs, params, state, scratch, steps);
    }
    // A batch of kAlignedBatch steps or more runs on 64-byte aligned copies of x, x_prev and v,
    // copied back after it: malloc puts the state's arrays (large blocks) 16 bytes past a page,
    // and the kernels' vector loads and stores of them then split across two cache lines
    // (docs/performance.md, "Instruction-set levels"). The same operations on the same values:
    // the same bits. A shorter batch works on the state itself.
    const bool aligned = steps >= kAlignedBatch;
    double* x = state.x.data();
    double* xp = state.x_prev.data();
    double* v = state.v.data();
    if (aligned) {
      const std::size_t n = static_cast<std::size_t>(state.x.size());
      for (PageVector<double>* a : {&aligned_x_, &aligned_xp_, &aligned_v_}) {
        if (a->size() != n) a->resize(n);
      }
      std::copy(x, x + n, aligned_x_.data());
      std::copy(xp, xp + n, aligned_xp_.data());
      std::copy(v, v + n, aligned_v_.data());
      x = aligned_x_.data();
      xp = aligned_xp_.data();
      v = aligned_v_.data();
    }
    struct Context {
      const State* state;
      const StepScratch* scratch;
      double dt_s;
      double *x, *xp, *v;
    } context{&state, &scratch, params.dt_s, x, xp, v};
    GridKernel::Prescribe prescribe;
    prescribe.fn = [](void* c, int begin, int end) {
      const Context& p = *static_cast<const Context*>(c);
      apply_prescribed(*p.state, *p.scratch, p.dt_s, begin, end, p.x, p.xp, p.v);
    };
    prescribe.context = &context;
    int finite_steps = 0;
    if (grid_.active()) {
      finite_steps = grid_.step_n(model, params, x, xp, v, steps, prescribe);
      scratch.threads_used = grid_.last_step_threads();
    } else {
      finite_steps = lattice_.step_n(model, params, x, xp, v, steps, prescribe);
      scratch.threads_used = lattice_.last_step_threads();
    }
    if (aligned) {
      const std::size_t n = aligned_x_.size();
      std::copy(x, x + n, state.x.data());
      std::copy(xp, xp + n, state.x_prev.data());
      std::copy(v, v + n, state.v.data());
    }
    for (int k = 0; k < steps; ++k) state.time_s += params.dt_s;  // the bits of `steps` steps
    state.step += steps;
    return finite_steps;
  }
  // The grid fast path's team, when its last step ran there, for the World's checks; the
  // lattice's (its cubes are small: the checks are cheap) and the general path's OpenMP chunks
  // (no fixed thread) leave them on this thread.
  int team_threads() const override { return grid_.active() ? grid_.last_step_threads() : 1; }
  int node_thread(int node) const override { return grid_.active() ? grid_.node_thread(node) : 0; }
  void run_on_team(void (*fn)(void*, int), void* context) override {
    if (grid_.active()) {
      grid_.run_on_team(fn, context);
    } else {
      fn(context, 0);
    }
  }

 private:
  // The general path on params.threads OpenMP chunks or, while that is measured slower, on
  // one (thread_choice.h; the chunks give the same bits on any count).
  bool general_step(const Model& model, const Springs& springs, const StepParams& params,
                    State& state, StepScratch& scratch) {
    if (params.threads <= 1) {
      scratch.threads_used = 1;
      return central_difference_step(model, springs, params, state, scratch);
    }
    if (params.threads != general_threads_) {
      general_choice_ = ThreadChoice();
      general_threads_ = params.threads;
    }
    return general_choice_.timed([&](bool team) {
      StepParams p = params;
      if (!team) p.threads = 1;
      scratch.threads_used = p.threads;
      return central_difference_step(model, springs, p, state, scratch);
    });
  }

  static constexpr int kAlignedBatch = 8;
  GridKernel grid_;
  LatticeKernel lattice_;
  PageVector<double> aligned_x_, aligned_xp_, aligned_v_;  // a batch's copies of the state
  ThreadChoice general_choice_;
  int general_threads_ = 0;  // the thread count general_choice_ measures
};

}  // namespace

std::unique_ptr<Integrator> make_central_difference() {
  return std::make_unique<CentralDifference>();
}

}  // namespace mass_spring_sim
