// A deliberate data race, to prove that scripts/tsan.sh would see one: the same TSan options and
// suppressions as the real runs must report it (exit code 66), or the check is blind.
//
//   tsan_canary openmp    two OpenMP threads add to one unprotected sum (the core's threading)
//   tsan_canary threads   a std::thread and the main thread write one unprotected int (like a
//                         callback thread and the simulation loop touching the World)
#include <cstdio>
#include <cstring>
#include <thread>

namespace {

long openmp_race() {
  long sum = 0;
#pragma omp parallel for num_threads(2) schedule(static, 1)
  for (int i = 0; i < 10000; ++i) sum += i;  // the race: no reduction, no atomic
  return sum;
}

int g_shared = 0;

long thread_race() {
  std::thread other([] {
    for (int i = 0; i < 1000; ++i) ++g_shared;  // the race: no lock
  });
  for (int i = 0; i < 1000; ++i) ++g_shared;
  other.join();
  return g_shared;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc == 2 && std::strcmp(argv[1], "openmp") == 0) {
    std::printf("%ld\n", openmp_race());
    return 0;
  }
  if (argc == 2 && std::strcmp(argv[1], "threads") == 0) {
    std::printf("%ld\n", thread_race());
    return 0;
  }
  std::fprintf(stderr, "usage: tsan_canary openmp|threads\n");
  return 2;
}
