// The public headers' layout does not depend on the instruction set a user's code is compiled
// for (unaligned.h): abi_layout.cpp built with the package's flags and with -march=x86-64-v4
// sees the same sizes, alignments and offsets.
#include <gtest/gtest.h>

#include <string>

#include "abi_layout.h"
#include "mass_spring_sim/core/isa.h"

namespace mass_spring_sim {
namespace {

TEST(Abi, PublicTypesHaveOneLayoutUnderEveryFlag) {
  if (cpu_isa_level() != IsaLevel::kAvx512) {
    GTEST_SKIP() << "the -march=x86-64-v4 copy needs a CPU with avx512";
  }
  const test::AbiLayout base = test::abi_layout_default();
  const test::AbiLayout wide = test::abi_layout_avx512();
  ASSERT_EQ(base.count, wide.count);
  ASSERT_GT(base.count, 20);
  for (int k = 0; k < base.count; ++k) {
    EXPECT_EQ(std::string(base.name[k]), wide.name[k]);
    EXPECT_EQ(base.value[k], wide.value[k]) << base.name[k];
  }
}

}  // namespace
}  // namespace mass_spring_sim
