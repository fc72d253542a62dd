# Sanitizer and fuzzing builds of the ROS-free core, outside catkin (scripts/sanitize.sh,
# scripts/fuzz.sh). Built with clang into its own directory (.ws/sanitize by default):
#
#   cmake -S fuzz -B .ws/sanitize -DCMAKE_CXX_COMPILER=clang++ && cmake --build .ws/sanitize
#
# Targets
#   fuzz_scene       libFuzzer target: parse_scene + build_model, then a World stepped a few
#                    steps (fuzz_scene.cpp); -fsanitize=fuzzer,address,undefined
#   test_core_asan   the core gtests (same sources as test_core) under ASan + UBSan
#   mass_spring_run_asan  the batch runner, which test_runner.cpp runs as a child process
#
# The core sources are compiled once, straight from src/core, with ASan, UBSan (no recovery: the
# first report aborts) and libFuzzer's coverage instrumentation (fuzzer-no-link), and shared by
# the three targets. Nothing here is part of the catkin build.
cmake_minimum_required(VERSION 3.10)
project(mass_spring_sim_sanitize CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "libFuzzer needs clang: configure with -DCMAKE_CXX_COMPILER=clang++")
endif()

get_filename_component(MSS_ROOT "${CMAKE_CURRENT_SOURCE_DIR}/.." ABSOLUTE)

find_package(Eigen3 REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(OpenMP REQUIRED)
find_package(GTest REQUIRED)
find_package(Threads REQUIRED)

# -O1 keeps the sanitizers' stack traces readable and the run fast enough.
set(MSS_SAN_FLAGS -fsanitize=address,undefined -fno-sanitize-recover=all
    -fno-omit-frame-pointer)
# -ffp-contract=off as in the package (CMakeLists.txt): the kernels' levels give the same bits.
add_compile_options(-O1 -g -fno-math-errno -ffp-contract=off -Wall -Wextra -Wpedantic)
add_compile_options(${MSS_SAN_FLAGS})
add_link_options(${MSS_SAN_FLAGS})

# Every source of the core, its private folders (integrators/, stages/, fast_path/) included.
# fast_path/kernels.cpp is compiled once per instruction-set level (cmake/isa_kernels.cmake).
file(GLOB_RECURSE MSS_CORE_SOURCES ${MSS_ROOT}/src/core/*.cpp)
list(FILTER MSS_CORE_SOURCES EXCLUDE REGEX "/fast_path/kernels\\.cpp$")
include(${MSS_ROOT}/cmake/isa_kernels.cmake)
mss_isa_kernels(mss_kernels_san ${MSS_ROOT} MSS_ISA_OBJECTS)
add_library(mss_core_san STATIC ${MSS_CORE_SOURCES} ${MSS_ISA_OBJECTS})
target_include_directories(mss_core_san PUBLIC ${MSS_ROOT}/include ${MSS_ROOT}/src/core)
target_include_directories(mss_core_san SYSTEM PUBLIC ${EIGEN3_INCLUDE_DIR})
target_link_libraries(mss_core_san PUBLIC yaml-cpp OpenMP::OpenMP_CXX)
# Coverage feedback for libFuzzer in the code under test; the runtime is linked only into
# fuzz_scene (the other targets get the sanitizers' no-op coverage hooks).
target_compile_options(mss_core_san PRIVATE -fsanitize=fuzzer-no-link)
foreach(level ${MSS_ISA_LEVELS})
  target_compile_options(mss_kernels_san_${level} PRIVATE -fsanitize=fuzzer-no-link)
endforeach()

# --- libFuzzer target --------------------------------------------------------------------------
add_executable(fuzz_scene fuzz_scene.cpp)
target_compile_options(fuzz_scene PRIVATE -fsanitize=fuzzer)
target_link_options(fuzz_scene PRIVATE -fsanitize=fuzzer)
target_link_libraries(fuzz_scene mss_core_san)

# --- the batch runner (test_runner.cpp runs it) -----------------------------------------------
add_executable(mass_spring_run_asan ${MSS_ROOT}/src/tools/mass_spring_run.cpp
               ${MSS_ROOT}/src/tools/run_options.cpp)
target_include_directories(mass_spring_run_asan PRIVATE ${MSS_ROOT}/src/tools)
target_link_libraries(mass_spring_run_asan mss_core_san)

# --- core tests ---------------------------------------------------------------------------------
# Every test/core/test_*.cpp, as in test_core (CMakeLists.txt). alloc_counter.cpp replaces the
# global operator new with a counting malloc wrapper; that is kept: ASan intercepts the malloc
# and free underneath, so the heap is still checked (only new/delete mismatch detection is lost
# for plain new), and the zero-allocations-per-step test keeps running.
file(GLOB MSS_CORE_TESTS ${MSS_ROOT}/test/core/test_*.cpp)
# test_abi.cpp's two copies of abi_layout.cpp.
mss_abi_layouts(mss_abi_san ${MSS_ROOT} mss_core_san MSS_ABI_OBJECTS)
# The tools the tests use too: the trade study's problems and the Newton oracle of backward Euler.
add_executable(test_core_asan ${MSS_CORE_TESTS} ${MSS_ABI_OBJECTS}
               ${MSS_ROOT}/test/core/alloc_counter.cpp
               ${MSS_ROOT}/test/core/main.cpp ${MSS_ROOT}/src/tools/trade_study.cpp
               ${MSS_ROOT}/src/tools/backward_euler.cpp)
target_include_directories(test_core_asan PRIVATE ${MSS_ROOT}/src/tools)
target_link_libraries(test_core_asan mss_core_san GTest::GTest Threads::Threads)
target_compile_definitions(test_core_asan PRIVATE
  MSS_SOURCE_DIR="${MSS_ROOT}"
  MSS_RUNNER="$<TARGET_FILE:mass_spring_run_asan>")
add_dependencies(test_core_asan mass_spring_run_asan)
