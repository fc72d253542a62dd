// Heap allocations per step once a scene is built (the step allocates nothing). Every global
// operator new is replaced by a counting one; the program builds the scene, then counts the
// allocations made by World::step over many steps (which include the periodic energy check and
// snapshot, every 32 steps). Prints one line per scene; exits 1 if any step allocated.
//
//   mss_bench_alloc [steps]
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <new>
#include <string>

#include "bench_scenes.h"

namespace {
std::atomic<long> g_allocations{0};
}  // namespace

void* operator new(std::size_t size) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size ? size : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) { return operator new(size); }
void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  return std::malloc(size ? size : 1);
}
void* operator new[](std::size_t size, const std::nothrow_t& t) noexcept {
  return operator new(size, t);
}
void* operator new(std::size_t size, std::align_val_t align) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  const std::size_t a = static_cast<std::size_t>(align);
  if (void* p = std::aligned_alloc(a, (size + a - 1) / a * a)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size, std::align_val_t align) { return operator new(size, align); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }

namespace {

// Counts the allocations of `steps` steps of a freshly built world with integrator `type`;
// prints the total and the largest count in one step. True when there were none.
bool check(const std::string& name, const std::string& yaml, mass_spring_sim::IntegratorType type,
           int steps) {
  mass_spring_sim::World w = mass_spring_sim::bench::make_world(yaml);
  w.set_integrator(type);
  long first = 0;
  {
    // The first step after build (and after choosing the integrator), reported apart.
    const long before = g_allocations.load();
    w.step();
    first = g_allocations.load() - before;
  }
  long total = 0, worst = 0;
  for (int k = 0; k < steps; ++k) {
    const long before = g_allocations.load();
    w.step();
    const long a = g_allocations.load() - before;
    total += a;
    if (a > worst) worst = a;
  }
  std::printf(
      "%-12s %-20s %6d steps: %ld allocations in total, %.3f per step, at most %ld in one step "
      "(first step after build: %ld)\n",
      name.c_str(), mass_spring_sim::integrator_name(type).c_str(), steps, total,
      static_cast<double>(total) / steps, worst, first);
  return total == 0 && first == 0;
}

}  // namespace

int main(int argc, char** argv) {
  const int steps = argc > 1 ? std::atoi(argv[1]) : 1000;
  mass_spring_sim::bench::ClothSpec cloth;
  cloth.rows = cloth.cols = 64;
  bool ok = true;
  using mass_spring_sim::IntegratorType;
  for (IntegratorType type :
       {IntegratorType::kCentralDifference, IntegratorType::kSymplecticEuler,
        IntegratorType::kVelocityVerlet, IntegratorType::kRk4, IntegratorType::kImplicitEuler,
        IntegratorType::kProjectiveDynamics, IntegratorType::kVertexBlockDescent,
        IntegratorType::kBdf2}) {
    ok = check("cloth64", mass_spring_sim::bench::cloth_yaml(cloth), type, steps) && ok;
    ok = check("cube8", mass_spring_sim::bench::cube_yaml(8), type, steps) && ok;
  }
  std::printf("zero allocations per step: %s\n", ok ? "yes" : "NO");
  return ok ? 0 : 1;
}
