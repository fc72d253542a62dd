// The layout of the core's public types as one translation unit sees it (abi_layout.cpp), for
// test_abi.cpp: abi_layout.cpp is compiled twice, with the package's flags and with
// -march=x86-64-v4 (CMakeLists.txt), and the two must agree (unaligned.h says why).
#pragma once

#include <cstddef>

namespace mass_spring_sim {
namespace test {

constexpr int kAbiEntries = 24;
struct AbiLayout {
  const char* name[kAbiEntries];
  std::size_t value[kAbiEntries];
  int count;
};

AbiLayout abi_layout_default();  // the package's flags
AbiLayout abi_layout_avx512();   // -march=x86-64-v4: call only on a CPU with avx512 (isa.h)

}  // namespace test
}  // namespace mass_spring_sim
