// The choice of the kernels' instruction-set level (isa.h) and the table in use (kernels.h).
#include "mass_spring_sim/core/isa.h"

#include <atomic>
#include <cstdlib>
#include <cstring>
#include <mutex>

#include "fast_path/kernels.h"

namespace mass_spring_sim {

namespace {

const char* const kVariable = "MASS_SPRING_SIM_ISA";

const KernelTable* table_of(IsaLevel level) {
  switch (level) {
    case IsaLevel::kAvx512:
      return &isa_avx512::kTable;
    case IsaLevel::kAvx2:
      return &isa_avx2::kTable;
    case IsaLevel::kBaseline:
      break;
  }
  return &isa_baseline::kTable;
}

// The table in use: null until isa_level() first chose one.
std::atomic<const KernelTable*> g_table{nullptr};
std::atomic<int> g_level{0};
std::once_flag g_chosen;
std::string g_error;  // choose_isa_level's refusal at the first choice, empty if none

void use(IsaLevel level) {
  g_level.store(static_cast<int>(level));
  g_table.store(table_of(level));
}

void choose_once() {
  std::call_once(g_chosen, [] {
    IsaLevel level = IsaLevel::kBaseline;
    try {
      if (!choose_isa_level(std::getenv(kVariable), cpu_isa_level(), &level, &g_error)) return;
    } catch (const IsaError& e) {
      g_error = e.what();
      return;
    }
    use(level);
  });
  if (!g_error.empty()) throw IsaError(g_error);
}

}  // namespace

const char* isa_name(IsaLevel level) {
  switch (level) {
    case IsaLevel::kAvx512:
      return "avx512";
    case IsaLevel::kAvx2:
      return "avx2";
    case IsaLevel::kBaseline:
      break;
  }
  return "baseline";
}

IsaLevel cpu_isa_level() {
  // GCC knows the x86-64 levels by name: v3 is AVX2, FMA, BMI1/2, F16C, MOVBE, LZCNT; v4 adds
  // AVX-512 F, BW, CD, DQ, VL (and the operating system saving the registers). Clang 14 (the
  // sanitizer builds, fuzz/) knows the features only: their main ones.
  __builtin_cpu_init();
#if defined(__clang__)
  const bool v2 = __builtin_cpu_supports("sse4.2") && __builtin_cpu_supports("popcnt");
  const bool v3 = v2 && __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") &&
                  __builtin_cpu_supports("bmi2");
  const bool v4 = v3 && __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
                  __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512vl") &&
                  __builtin_cpu_supports("avx512cd");
#else
  const bool v2 = __builtin_cpu_supports("x86-64-v2");
  const bool v3 = __builtin_cpu_supports("x86-64-v3");
  const bool v4 = __builtin_cpu_supports("x86-64-v4");
#endif
  if (v4) return IsaLevel::kAvx512;
  if (v3) return IsaLevel::kAvx2;
  if (v2) return IsaLevel::kBaseline;
  throw IsaError(
      "this CPU lacks x86-64-v2 (SSE4.2, POPCNT), the least the core's kernels are built for");
}

bool choose_isa_level(const char* requested, IsaLevel cpu, IsaLevel* out, std::string* error) {
  if (requested == nullptr || requested[0] == '\0') {
    *out = cpu;
    return true;
  }
  const IsaLevel levels[] = {IsaLevel::kBaseline, IsaLevel::kAvx2, IsaLevel::kAvx512};
  for (IsaLevel level : levels) {
    if (std::strcmp(requested, isa_name(level)) != 0) continue;
    if (static_cast<int>(level) > static_cast<int>(cpu)) {
      *error = std::string(kVariable) + "=" + requested + ": this CPU lacks " + requested +
               " (its best level is " + isa_name(cpu) + ")";
      return false;
    }
    *out = level;
    return true;
  }
  *error = std::string(kVariable) + "=" + requested +
           ": no such level (expected baseline, avx2 or avx512)";
  return false;
}

IsaLevel isa_level() {
  choose_once();
  return static_cast<IsaLevel>(g_level.load());
}

const char* isa_level_name() { return isa_name(isa_level()); }

bool set_isa_level(IsaLevel level, std::string* error) {
  const IsaLevel cpu = cpu_isa_level();
  if (static_cast<int>(level) > static_cast<int>(cpu)) {
    *error = std::string("this CPU lacks ") + isa_name(level) + " (its best level is " +
             isa_name(cpu) + ")";
    return false;
  }
  // The first choice is made (and a bad MASS_SPRING_SIM_ISA is not overridden silently).
  isa_level();
  use(level);
  return true;
}

const KernelTable& active_kernels() {
  const KernelTable* table = g_table.load(std::memory_order_relaxed);
  if (table == nullptr) {
    isa_level();
    table = g_table.load();
  }
  return *table;
}

}  // namespace mass_spring_sim
