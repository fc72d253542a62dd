// The instruction-set level the core's hot kernels run at. The core is built for every x86-64
// CPU (no -march flag in its build settings or in what it exports); only the fast paths' inner
// loops (src/core/fast_path/kernels.cpp: spring rows, node-row loads, gathers and the update of
// Eq. 11) are compiled three times, for x86-64-v2 ("baseline"), x86-64-v3 ("avx2": AVX2 and
// FMA) and x86-64-v4 ("avx512"), and one set is chosen once, at the first call of isa_level(),
// from what the CPU has. The environment variable MASS_SPRING_SIM_ISA (baseline, avx2 or
// avx512) asks for a lower level; a level the CPU lacks, or a name that is no level, is refused.
// Every level gives the same bits: the same operations in the same order, the kernels' fused
// multiply-adds exact at every level (docs/architecture.md, "Instruction sets").
#pragma once

#include <stdexcept>
#include <string>

namespace mass_spring_sim {

enum class IsaLevel { kBaseline = 0, kAvx2 = 1, kAvx512 = 2 };

// "baseline", "avx2", "avx512".
const char* isa_name(IsaLevel level);
// The highest level this CPU runs. Throws IsaError on a CPU without x86-64-v2 (SSE4.2 and
// POPCNT), the least the kernels are built for.
IsaLevel cpu_isa_level();

// The level MASS_SPRING_SIM_ISA asks for: `requested` its value (nullptr or empty: not set,
// the CPU's best), `cpu` the CPU's best. False, with a message that names the variable and the
// value, for a name that is no level or a level above `cpu`; *out is then unchanged.
bool choose_isa_level(const char* requested, IsaLevel cpu, IsaLevel* out, std::string* error);

// What isa_level() throws when MASS_SPRING_SIM_ISA cannot be honoured (choose_isa_level's
// message).
class IsaError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The level in use. The first call chooses it (choose_isa_level with the CPU's best and
// MASS_SPRING_SIM_ISA) and throws IsaError if that refuses; World's constructor makes that call,
// so a program with a bad setting stops before it simulates anything. Thread-safe.
IsaLevel isa_level();
// isa_name(isa_level()): the level for /diagnostics and the batch runner's JSON ("isa").
const char* isa_level_name();

// Runs the kernels at `level` from the next step of any World on (tests, tools, a node
// parameter). False, with the reason, if this CPU lacks it (nothing changes). Not while another
// thread steps a World.
bool set_isa_level(IsaLevel level, std::string* error);

}  // namespace mass_spring_sim
