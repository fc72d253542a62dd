// What a world reports about itself: energies, strain, counts, instability.
#pragma once

#include <cstdint>
#include <string>

namespace mass_spring_sim {

struct Diagnostics {
  double time_s = 0.0;
  std::int64_t steps = 0;
  double kinetic_energy_j = 0.0;        // sum 1/2 m |v|^2 over live nodes
  double elastic_energy_j = 0.0;        // sum 1/2 k (l - l0)^2 over live springs
  double gravitational_energy_j = 0.0;  // -sum m g . x over live nodes
  double potential_energy_j() const { return elastic_energy_j + gravitational_energy_j; }
  double total_energy_j() const { return kinetic_energy_j + potential_energy_j(); }
  double max_strain = 0.0;              // max |l - l0| / l0 over live springs
  int live_nodes = 0;
  int live_springs = 0;
  int pinned_nodes = 0;
  int grabbed_nodes = 0;
  int instability_events = 0;
  double time_step_s = 0.0;
  double critical_time_step_s = 0.0;
};

}  // namespace mass_spring_sim
