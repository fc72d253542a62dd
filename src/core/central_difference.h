// The paper's explicit central-difference integrator (Eqs. 3-11), per degree of freedom.
//
// Equation of motion (Eq. 3):  M u'' + C u' = f_ext - f_int,  C = c M, M diagonal (lumped).
// Central differences (Eqs. 4-5):
//   u''_t = (u_{t+dt} - 2 u_t + u_{t-dt}) / dt^2,   u'_t = (u_{t+dt} - u_{t-dt}) / (2 dt)
// Substituting gives an update with no matrix to solve, one degree of freedom at a time (Eqs. 7-8,
// 10-11):
//   u_{t+dt} = [ dt^2 (f_ext - f_int)_t / m + 2 u_t - (1 - c dt/2) u_{t-dt} ] / (1 + c dt/2)
// Starting procedure (Eq. 6): u_{-dt} = u_0 - dt u'_0 + (dt^2 / 2) u''_0, u''_0 from Eq. 3.
//
// Damping velocity: the spring damping of Eq. 2 needs a velocity at t, but the centred one needs
// u_{t+dt}. We use the lagged velocity (u_t - u_{t-dt}) / dt, which keeps the scheme explicit,
// makes spring damping first-order accurate (test_physics.cpp checks it), and lowers the
// stability limit to dt_cr = (2/omega)(sqrt(1 + xi^2) - xi) (stability.h). The environmental
// damping C = cM stays centred (it is diagonal), so it costs neither accuracy nor stability.
//
// Cost per step: one pass over the springs (about 30 flops each) and one over the nodes.
#pragma once

#include "mass_spring_sim/core/integrator.h"

namespace mass_spring_sim {

// One step of Eq. 11 over all nodes, then the prescribed nodes are put at their targets.
// Returns false if any position became non-finite (the state is then garbage: roll back).
bool central_difference_step(const Model& model, const Springs& active_springs,
                             const StepParams& params, State& state, StepScratch& scratch);

// Eq. 6: sets x_prev from x, v and the acceleration at the current time, for step `dt_s`.
// Called at start and whenever dt changes, or when switching to this method.
void central_difference_start(const Model& model, const Springs& active_springs,
                              const StepParams& params, State& state, StepScratch& scratch);

}  // namespace mass_spring_sim
