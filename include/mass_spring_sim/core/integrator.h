// The integrator ladder: one interface, six methods (src/core/integrators/). Users trade speed for
// accuracy by choosing one; the trade study (mass_spring_trade) measures the trade.
//
// Canonical state between steps: positions x = u_t, velocities v at t, and x_prev = u_{t-dt}.
// Every method keeps all three up to date, so that the world can switch methods at any step
// (prepare() makes the state consistent for the new method, e.g. Eq. 6 for central difference).
#pragma once

#include <Eigen/Core>
#include <memory>
#include <vector>

#include "mass_spring_sim/core/forces.h"
#include "mass_spring_sim/core/model.h"
#include "mass_spring_sim/core/settings.h"
#include "mass_spring_sim/core/unaligned.h"
#include "mass_spring_sim/core/world_state.h"

namespace mass_spring_sim {

struct StepParams {
  double dt_s = 1e-3;
  double environment_damping_per_s = 0.0;  // c in C = cM
  Eigen::Vector3d gravity_m_per_s2{0.0, 0.0, -9.81};
  bool spring_damping = false;  // false: no damping term in the force loop at all
  int projective_iterations = 10;
  int vbd_iterations = 10;  // Gauss-Seidel sweeps per step of vbd
  bool vbd_multigrid = true;  // a multigrid correction before each sweep of vbd
  int threads = 1;  // of the central-difference force pass (results identical on any count)
  bool fast_path = true;  // central difference may take the grid fast path (grid_kernel.h)
};

// Buffers shared by the methods, sized once at scene build: a step allocates nothing (except the
// sparse solver of implicit_euler, see there).
struct StepScratch {
  Matrix3Xd force;        // total spring force on each node [N], 3 x N
  std::vector<int> fixed_nodes;  // nodes whose motion is prescribed (pinned, grabbed, cut)
  std::vector<std::uint8_t> fixed;  // shape N: 1 for the nodes in fixed_nodes
  // Force on each spring's j end [N], 3 x S_active; sized by central difference's prepare for
  // its general path only (empty on the grid fast path).
  Matrix3Xd spring_force;
  bool fast_path = false;           // set by central difference's prepare: a fast path,
  bool lattice_path = false;        // the lattice's (cubes) rather than the grid's (cloths)
  int threads_used = 1;  // threads central difference's last step ran on (thread_choice.h)
  SpringIncidence incidence;        // springs of each node, for the gather (forces.h)
};

class Integrator {
 public:
  virtual ~Integrator() = default;
  virtual IntegratorType type() const = 0;
  // Largest stable omega * dt for the top mode with damping ratio xi (linear analysis);
  // +inf for an unconditionally stable method.
  virtual double stable_omega_dt(double damping_ratio) const = 0;
  // True if C = cM enters explicitly (at v_t), so that it counts in the top mode's damping
  // ratio (xi += c / (2 omega)); central difference centres it, the implicit methods solve it.
  virtual bool explicit_environment_damping() const { return false; }
  // After any change of dt, topology, pins or parameters: (re)builds the method's caches
  // (buffers, sparse patterns, factorisations). Reads the state, does not change it. May
  // allocate.
  virtual void prepare(const Model& model, const Springs& springs, const StepParams& params,
                       const State& state, StepScratch& scratch) = 0;
  // When dt changes or the world switches to this method: makes the state consistent for it
  // from (x, v) (central difference: x_prev by Eq. 6). Default: nothing to do.
  virtual void restart(const Model& /*model*/, const Springs& /*springs*/,
                       const StepParams& /*params*/, State& /*state*/,
                       StepScratch& /*scratch*/) {}
  // Fields the method carries from one step to the next besides the State, each 3 x N
  // (velocity Verlet: a_t; implicit Euler: the warm start dv of conjugate gradients), so that a
  // saved state resumes on exactly the same next step. Valid after prepare(); set_carried()
  // takes what carried() gave for the same model (sizes checked by the World). Default: none.
  virtual std::vector<Matrix3Xd> carried() const { return {}; }
  virtual void set_carried(const std::vector<Matrix3Xd>& /*fields*/) {}
  // One step of dt. Returns false if a position became non-finite.
  virtual bool step(const Model& model, const Springs& springs, const StepParams& params,
                    State& state, StepScratch& scratch) = 0;
  // `steps` steps of dt with nothing between them but the prescribed nodes (World::step_n runs
  // the steps between two blow-up checks so when the scene has no contact and no tearing).
  // Returns how many steps ended with every position finite before the first that did not
  // (`steps` if all did). At a non-finite step a method may stop (the default: step() in a
  // loop) or run on to the end of the batch (the grid fast path, whose team does not stop
  // in the middle); the World rolls back either way, and the state is then not used.
  virtual int step_n(const Model& model, const Springs& springs, const StepParams& params,
                     State& state, StepScratch& scratch, int steps) {
    for (int k = 0; k < steps; ++k) {
      if (!step(model, springs, params, state, scratch)) return k;
    }
    return steps;
  }
  // The threads of the last step, for passes over the state between steps (World's blow-up
  // check and its snapshot): run_on_team(fn, context) calls fn(context, t) for every
  // t < team_threads() (t = 0 on this thread) and returns when all have returned;
  // node_thread(n) < team_threads() is the thread that updated node n in the last step, whose
  // cache holds it. Which thread runs what must not change a result. Default: this thread.
  virtual int team_threads() const { return 1; }
  virtual int node_thread(int /*node*/) const { return 0; }
  virtual void run_on_team(void (*fn)(void*, int), void* context) { fn(context, 0); }
};

std::unique_ptr<Integrator> make_integrator(IntegratorType type);

// Shared pieces of the methods (integrator.cpp).
//
// a = g + f / m - c v on free nodes, 0 on fixed ones, with the spring forces f of Eqs. 1-2 at
// (x, v). Uses scratch.force. Shapes 3 x N.
void accelerations(const Model& model, const Springs& springs, const StepParams& params,
                   const Matrix3Xd& x, const Matrix3Xd& v, StepScratch& scratch,
                   Matrix3Xd& a);
// Puts the prescribed nodes at their targets after a step (x_prev must hold u_t): a pinned or
// grabbed node gets u_{t+dt} = target and v = (target - u_t)/dt, a cut node stays where it was.
void apply_prescribed(State& state, const StepScratch& scratch, double dt_s);
// The same for the prescribed nodes n in [begin_node, end_node) only (the grid fast path's
// threads, each over the nodes of its rows).
void apply_prescribed(State& state, const StepScratch& scratch, double dt_s, int begin_node,
                      int end_node);
// The same on arrays that stand for the state's x, x_prev and v (3 per node, as Matrix3Xd
// stores them; the fast paths' aligned copies), the targets and flags taken from `state`.
void apply_prescribed(const State& state, const StepScratch& scratch, double dt_s,
                      int begin_node, int end_node, double* x, const double* x_prev, double* v);
// True if every entry is finite (a reduction the compiler vectorises).
bool all_finite(const Matrix3Xd& m);

}  // namespace mass_spring_sim
