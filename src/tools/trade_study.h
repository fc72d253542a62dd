// The speed-accuracy trade study (issue 22): reference problems x integrators x time steps, shared
// by the tool mass_spring_trade (CSV for scripts/plot_trade.py) and the self-check in
// test/core/test_trade_study.cpp.
//
// What makes a figure of this study mean something:
// - every run of a problem ends at exactly the problem's time T: dt = T / n, and the steps of one
//   method halve exactly (n, 2n, 4n, ...), so that errors at the same instant are compared;
// - every reference states its own error (a closed form, or two fine solutions), and a problem
//   whose reference error is not at least 100x below the smallest error quoted for it is refused;
// - the metrics are well conditioned (no chaotic amplification of differences), and on problems
//   with a smooth solution each method's observed order over its three smallest steps must be
//   within kOrderTolerance of its nominal order.
#pragma once

#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "mass_spring_sim/core/integrator.h"
#include "mass_spring_sim/core/model.h"
#include "mass_spring_sim/core/world.h"

namespace mass_spring_sim {
namespace trade {

// One rung of the ladder: the method, its nominal order and its time steps. The one place that
// lists the methods: a new rung added here runs in every problem of the study.
struct Rung {
  IntegratorType type;
  // Nominal order of the error in dt (0: none claimed, the order is not checked). `order_damped`
  // holds when the scene's springs have damping d > 0 (environment damping c keeps `order`).
  // `order_invariant` holds for a metric that is invariant under a smooth change of variables
  // close to the identity (a period): symplectic Euler is conjugate to Stormer-Verlet (it is
  // Verlet with the velocity sampled half a step off), so its period is second order.
  double order;
  double order_damped;
  double order_invariant;
  // Steps: the largest step is at most `first_factor` x the unit, then `levels` exact halvings
  // (`levels_quick` in the quick study). The unit is the method's own critical step for an
  // explicit method, the central-difference critical step for an unconditionally stable one.
  bool unit_is_cd_critical;
  double first_factor;
  int levels;
  int levels_quick;
  const char* order_note;  // why the order is what it is (for the summary)
};
const std::vector<Rung>& ladder();
const Rung& rung(IntegratorType type);

// How far an observed order may lie from the nominal one.
constexpr double kOrderTolerance = 0.3;
// A reference must be this many times below the smallest error quoted for its problem.
constexpr double kReferenceMargin = 100.0;

// What a run records for the metric: the values it needs (sampled positions, crossing times,
// an error against a closed form, ...).
using Record = std::vector<double>;

struct Problem {
  std::string name;
  std::string description;  // one line: scene, metric, horizon
  std::string yaml;
  double duration_s = 1.0;  // T: every run ends here exactly
  // Order-checked: the solution is smooth and the metric a smooth function of dt.
  bool smooth = true;
  // The metric is a period (Rung::order_invariant applies).
  bool invariant_metric = false;
  // Labelled chaotic (amplifies any difference) and kept out of the recommendation.
  bool chaotic = false;
  // Number of equally spaced sample instants over (0, T] the observer is called at; every step
  // count of the problem is a multiple of it, so the samples fall on steps exactly.
  int samples = 1;
  std::function<void(Model&)> edit_model;  // initial-state edit, optional
  std::function<void(World&)> setup;       // grabs etc. before the first step, optional
  // Prescribed motion: called before each step with the time the step ends at, optional.
  std::function<void(World&, double t_next_s)> drive;
  // Called at t = 0 (step 0) and after every step with the exact time n T / steps; `sample` is
  // true at the sample instants (and at T).
  std::function<void(const World&, double t_s, bool sample, Record*)> observe;
  // Error of a run's record against the reference's (dimensionless).
  std::function<double(const Record& run, const Record& reference)> error;
  // The reference: a closed form (the record holds the error itself, `closed_form_error` states
  // the rounding of the closed form), or two fine RK4 runs (Richardson), or an equilibrium from
  // two long implicit-Euler runs.
  enum class Reference { kClosedForm, kRk4Richardson, kEquilibrium } reference =
      Reference::kClosedForm;
  double closed_form_error = 0.0;
  // kRk4Richardson: the reference step is the smallest RK4 step of the study over this.
  int reference_refinement = 8;
  // Extra halvings for the unconditionally stable rungs (negative: fewer). Their errors reach the
  // asymptotic range only where the step resolves the motion: on the closed-form problems the
  // motion is near the top frequency, far below the critical step; on a stiff cloth dragged
  // slowly it is at many critical steps.
  int implicit_extra_levels = 0;
  // Extra halvings for single rungs, on top of the above (negative: fewer): a first-order method
  // not yet asymptotic at its three smallest steps, or one whose smallest steps reach a floor of
  // rounding, not of its discretisation.
  std::vector<std::pair<IntegratorType, int>> rung_extra_levels;
  // False: the unconditionally stable rungs' orders are not checked on this problem (the reason
  // in implicit_order_note): their error at every affordable step is the damping of stiff modes
  // the problem rings, a plateau, not their order. Their runs are still reported.
  bool implicit_order_checked = true;
  std::string implicit_order_note;
  // kEquilibrium: implicit Euler at this step [s] for 4 and 8 x duration_s.
  double equilibrium_step_s = 0.0;
};

// The problems of the full or the quick study.
std::vector<Problem> problems(bool quick);

struct Run {
  IntegratorType type = IntegratorType::kCentralDifference;
  long long steps = 0;
  double dt_s = 0.0;
  double dt_over_cd_critical = 0.0;
  double end_time_s = 0.0;  // the world's clock after the last step
  double error = 0.0;       // +inf when unstable
  double cpu_per_sim_s = 0.0;
  bool stable = true;
};

struct OrderCheck {
  IntegratorType type;
  double nominal = 0.0;      // 0: none claimed
  double observed = 0.0;     // slope of log error over log dt, three smallest steps
  bool checked = false;      // smooth problem and an order claimed
  bool ok = true;
};

struct ProblemResult {
  Problem problem;
  bool spring_damping = false;
  double cd_critical_s = 0.0;
  double reference_error = 0.0;  // stated error of the reference, same units as the errors
  std::string reference_note;
  double smallest_error = 0.0;   // smallest finite error quoted over the runs
  bool reference_ok = true;      // reference_error * kReferenceMargin <= smallest_error
  std::vector<Run> runs;
  std::vector<OrderCheck> orders;
};

// Step counts of one method on a problem: n_0 (a multiple of problem.samples with
// T / n_0 <= first_factor x unit), then exact doublings.
std::vector<long long> step_counts(const Problem& problem, const Rung& rung, double unit_s,
                                   bool quick);

// One run: `steps` steps of T / steps. `reference` may be null (the record is returned in
// `record`, for the reference runs).
Run run_once(const Problem& problem, IntegratorType type, long long steps, double cd_critical_s,
             const Record* reference, Record* record);

// Observed order: least-squares slope of log(error) over log(dt) of the given runs (all stable
// with error > 0), NaN otherwise.
double observed_order(const std::vector<Run>& runs);

// Runs a problem under the whole ladder. `progress` (may be null) gets one line per run.
ProblemResult run_problem(const Problem& problem, bool quick,
                          const std::function<void(const std::string&)>& progress);

World make_world(const Problem& problem);

}  // namespace trade
}  // namespace mass_spring_sim
