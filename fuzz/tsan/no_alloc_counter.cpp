// test/core/alloc_counter.cpp replaces the global operator new, which ThreadSanitizer's runtime
// defines itself (the two cannot be linked together). The TSan build links this stand-in instead,
// so that the test files compile unchanged; scripts/tsan.sh runs none of the allocation-counting
// cases (they run in the normal and the ASan builds). It counts nothing, so each of those cases
// first checks that building a World moved the counter: run here, they fail, not pass.
#include "alloc_counter.h"

namespace mass_spring_sim {
namespace test {

std::size_t allocation_count() { return 0; }

}  // namespace test
}  // namespace mass_spring_sim
