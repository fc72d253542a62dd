#include "mass_spring_sim/core/integrator.h"

#include <algorithm>
#include <cmath>

#include "mass_spring_sim/core/forces.h"

namespace mass_spring_sim {

// Factories of the methods, one per file in src/core/integrators/ (and central_difference.cpp).
std::unique_ptr<Integrator> make_central_difference();
std::unique_ptr<Integrator> make_symplectic_euler();
std::unique_ptr<Integrator> make_velocity_verlet();
std::unique_ptr<Integrator> make_rk4();
std::unique_ptr<Integrator> make_implicit_euler();
std::unique_ptr<Integrator> make_projective_dynamics();
std::unique_ptr<Integrator> make_vertex_block_descent();
std::unique_ptr<Integrator> make_bdf2();  // vertex_block_descent.cpp

std::unique_ptr<Integrator> make_integrator(IntegratorType type) {
  switch (type) {
    case IntegratorType::kCentralDifference: return make_central_difference();
    case IntegratorType::kSymplecticEuler: return make_symplectic_euler();
    case IntegratorType::kVelocityVerlet: return make_velocity_verlet();
    case IntegratorType::kRk4: return make_rk4();
    case IntegratorType::kImplicitEuler: return make_implicit_euler();
    case IntegratorType::kProjectiveDynamics: return make_projective_dynamics();
    case IntegratorType::kVertexBlockDescent: return make_vertex_block_descent();
    case IntegratorType::kBdf2: return make_bdf2();
  }
  return make_central_difference();
}

void accelerations(const Model& model, const Springs& springs, const StepParams& params,
                   const Matrix3Xd& x, const Matrix3Xd& v, StepScratch& scratch,
                   Matrix3Xd& a) {
  scratch.force.setZero();
  add_spring_forces_at_velocity(springs, x, v, params.spring_damping, scratch.force);
  const int n = model.node_count();
  const double c = params.environment_damping_per_s;
  for (int i = 0; i < n; ++i) {
    // Eq. 3 solved for u'': u'' = g + f / m - c u'
    a.col(i) = params.gravity_m_per_s2 + scratch.force.col(i) * model.inv_mass[i] - c * v.col(i);
  }
  for (int i : scratch.fixed_nodes) a.col(i).setZero();
}

void apply_prescribed(State& state, const StepScratch& scratch, double dt_s) {
  apply_prescribed(state, scratch, dt_s, 0, static_cast<int>(state.alive.size()));
}

void apply_prescribed(State& state, const StepScratch& scratch, double dt_s, int begin_node,
                      int end_node) {
  apply_prescribed(state, scratch, dt_s, begin_node, end_node, state.x.data(),
                   state.x_prev.data(), state.v.data());
}

void apply_prescribed(const State& state, const StepScratch& scratch, double dt_s,
                      int begin_node, int end_node, double* x, const double* x_prev, double* v) {
  const double inv_dt = 1.0 / dt_s;
  // fixed_nodes is in ascending order (World::rebuild_fixed_nodes).
  const auto first = std::lower_bound(scratch.fixed_nodes.begin(), scratch.fixed_nodes.end(),
                                      begin_node);
  for (auto it = first; it != scratch.fixed_nodes.end() && *it < end_node; ++it) {
    const int n = *it;
    double* xn = x + 3 * n;
    const double* xp = x_prev + 3 * n;
    double* vn = v + 3 * n;
    if (state.alive[n] && (state.pinned[n] || state.grabbed[n])) {
      // Prescribed displacement: u_{t+dt} = target (a still pin has target = u_t).
      for (int c = 0; c < 3; ++c) {
        xn[c] = state.target(c, n);
        vn[c] = (xn[c] - xp[c]) * inv_dt;
      }
    } else {
      // Cut off the model: stays where it was, out of the simulation.
      for (int c = 0; c < 3; ++c) {
        xn[c] = xp[c];
        vn[c] = 0.0;
      }
    }
  }
}

bool all_finite(const Matrix3Xd& m) { return m.allFinite(); }

}  // namespace mass_spring_sim
