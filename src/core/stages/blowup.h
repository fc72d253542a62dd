// The blow-up monitor: a stage over (Model, WorldState) that World::step runs every kCheckEvery
// steps. Two signs of an explicit scheme past its stability limit:
// - growth rate: the kinetic energy grows more than kGrowthFactor times in each of
//   kGrowthChecks consecutive checks (64x in 96 steps). A passive system driven by gravity grows
//   at most polynomially and never trips it.
// - energy from nowhere: with no node prescribed, the total energy (kinetic + elastic +
//   gravitational) may only oscillate about its value after the last operation; a gain larger
//   than kEnergyGainFactor times the reference scale (kinetic + elastic + m |g| L, L the size of
//   the body) is blow-up, even when the geometric nonlinearity saturates the growth. The margin
//   is wide: the measured kinetic energy of a mode near the limit is up to 4x off.
// The energies are summed in chunks (forces.h, kEnergyChunk) on the threads of the last step,
// each chunk by the thread whose cache holds it, with the bits of World::diagnostics() on any
// thread count. What the checks cost is in docs/performance.md.
#pragma once

#include <string>
#include <vector>

#include "mass_spring_sim/core/integrator.h"
#include "mass_spring_sim/core/model.h"
#include "mass_spring_sim/core/world_state.h"

namespace mass_spring_sim {

constexpr int kCheckEvery = 32;
// The energy-from-nowhere bound needs the elastic energy, a pass over every spring, and a state
// that passes it is copied as the roll-back point: only every kTotalEnergyEvery-th check (every
// 128 steps) evaluates it. A gain that is slow is not urgent, and a fast one trips the growth
// rate, which every check still tests.
constexpr int kTotalEnergyEvery = 4;

// Kinetic 1/2 m |v|^2 and gravitational -m g . x energy of the live nodes [J], summed chunk by
// chunk in chunk order: what diagnostics() reports and the check compares.
struct NodeEnergies {
  double kinetic_j = 0.0, gravitational_j = 0.0;
};
NodeEnergies node_energies(const Model& model, const State& state);

class BlowUpMonitor {
 public:
  // Slots for one sum per chunk of the model's nodes and springs (none allocated later, when
  // springs are cut).
  explicit BlowUpMonitor(const Model& model);

  // The thread of each node chunk and, with `active`, of each spring chunk (its first spring's
  // node i): the thread whose last step updated the chunk's first node.
  void assign_chunk_threads(const Integrator& integrator, int node_count, const Springs* active);
  int node_chunk_thread(int chunk) const { return node_chunk_thread_[chunk]; }

  // The sums on the integrator's team, `total` with the elastic energy.
  EnergySums sums(const Model& model, const Springs& active, const State& state,
                  Integrator& integrator, bool total);

  // After an operation: the growth count starts again and the total-energy reference is taken
  // from `state`.
  static void reset(const Model& model, const Springs& active, const State& state,
                    BlowUpState* memory);
  static void take_reference(const Model& model, const Springs& active, const State& state,
                             BlowUpState* memory);

  // One check of `state`: "" when it passes, else what tripped. Prescribed nodes (`fixed_nodes`
  // that are grabbed) do work, so there is no energy bound while one is grabbed.
  std::string check(const Model& model, const Springs& active, const State& state,
                    const std::vector<int>& fixed_nodes, Integrator& integrator, bool total,
                    BlowUpState* memory);

 private:
  std::vector<double> chunk_kinetic_j_, chunk_gravitational_j_, chunk_elastic_j_;
  std::vector<int> node_chunk_thread_, spring_chunk_thread_;
};

}  // namespace mass_spring_sim
