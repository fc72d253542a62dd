# ThreadSanitizer builds (scripts/tsan.sh), outside catkin, with clang and its OpenMP runtime
# (libomp; GCC's libgomp is not instrumented for TSan and reports its own barriers):
#
#   cmake -S fuzz/tsan -B .ws/tsan -DCMAKE_CXX_COMPILER=clang++ \
#         -DMSS_GENERATED_INCLUDE=.ws/devel/include && cmake --build .ws/tsan
#
# Targets
#   test_core_tsan        the core gtests that run threads (the grid fast path and the general
#                         force pass on 2+ threads, the determinism tests across thread counts)
#   mass_spring_node_tsan the ROS node itself: src/core + src/ros + src/nodes, instrumented; the
#                         ROS libraries it links (roscpp, tf2_ros, interactive_markers, ...) are
#                         Debian's, not instrumented
#
# The node needs the headers catkin generates for this package's messages, services and
# dynamic_reconfigure configs: MSS_GENERATED_INCLUDE is the catkin devel space's include/
# directory (scripts/tsan.sh runs after the catkin build). Without it only test_core_tsan is built.
cmake_minimum_required(VERSION 3.10)
project(mass_spring_sim_tsan CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
# Release for NDEBUG, as in the product; the optimisation and debug flags below come after the
# build type's and override them.
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "ThreadSanitizer with OpenMP needs clang and libomp: "
                      "configure with -DCMAKE_CXX_COMPILER=clang++")
endif()
set(MSS_GENERATED_INCLUDE "" CACHE PATH
    "include/ of the catkin devel space (generated message and config headers)")

get_filename_component(MSS_ROOT "${CMAKE_CURRENT_SOURCE_DIR}/../.." ABSOLUTE)

find_package(Eigen3 REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(OpenMP REQUIRED)
find_package(GTest REQUIRED)
find_package(Threads REQUIRED)

# -O1 with line tables: stacks with file:line in the reports at a bearable speed (full debug
# information would only make the build slower). No -march flag, as in the package; its kernels
# once per instruction-set level (cmake/isa_kernels.cmake), with -ffp-contract=off for the same
# bits at each.
set(MSS_TSAN_FLAGS -fsanitize=thread -fno-omit-frame-pointer)
add_compile_options(-O1 -gline-tables-only -fno-math-errno -ffp-contract=off -Wall -Wextra)
add_compile_options(${MSS_TSAN_FLAGS})
add_link_options(${MSS_TSAN_FLAGS})

# Every source of the core, its private folders (integrators/, stages/, fast_path/) included.
file(GLOB_RECURSE MSS_CORE_SOURCES ${MSS_ROOT}/src/core/*.cpp)
list(FILTER MSS_CORE_SOURCES EXCLUDE REGEX "/fast_path/kernels\\.cpp$")
include(${MSS_ROOT}/cmake/isa_kernels.cmake)
mss_isa_kernels(mss_kernels_tsan ${MSS_ROOT} MSS_ISA_OBJECTS)
add_library(mss_core_tsan STATIC ${MSS_CORE_SOURCES} ${MSS_ISA_OBJECTS})
target_include_directories(mss_core_tsan PUBLIC ${MSS_ROOT}/include ${MSS_ROOT}/src/core)
target_include_directories(mss_core_tsan SYSTEM PUBLIC ${EIGEN3_INCLUDE_DIR})
target_link_libraries(mss_core_tsan PUBLIC yaml-cpp OpenMP::OpenMP_CXX)

# --- core tests that run threads -----------------------------------------------------------------
# scripts/tsan.sh selects the threaded cases with --gtest_filter; these files hold them.
# no_alloc_counter.cpp stands in for test/core/alloc_counter.cpp (see there).
add_executable(test_core_tsan
  no_alloc_counter.cpp
  ${MSS_ROOT}/test/core/main.cpp
  ${MSS_ROOT}/test/core/test_fast_path.cpp
  ${MSS_ROOT}/test/core/test_integrators.cpp
  ${MSS_ROOT}/test/core/test_lattice_path.cpp
  ${MSS_ROOT}/test/core/test_replay.cpp)
target_include_directories(test_core_tsan PRIVATE ${MSS_ROOT}/test/core)
target_link_libraries(test_core_tsan mss_core_tsan GTest::GTest Threads::Threads)
target_compile_definitions(test_core_tsan PRIVATE MSS_SOURCE_DIR="${MSS_ROOT}")

# --- the node ----------------------------------------------------------------------------------
if(MSS_GENERATED_INCLUDE)
  find_package(catkin REQUIRED COMPONENTS
    diagnostic_msgs diagnostic_updater dynamic_reconfigure geometry_msgs interactive_markers
    rosbag roscpp rosgraph_msgs roslib std_msgs std_srvs tf2 tf2_ros visualization_msgs)
  file(GLOB MSS_ROS_SOURCES ${MSS_ROOT}/src/ros/*.cpp)
  add_executable(mass_spring_node_tsan ${MSS_ROS_SOURCES} ${MSS_ROOT}/src/nodes/mass_spring_node.cpp)
  # The ROS layer's headers sit beside its sources (src/ros/, not installed): the node's main
  # includes them from src/nodes/.
  target_include_directories(mass_spring_node_tsan PRIVATE ${MSS_ROOT}/src/ros)
  target_include_directories(mass_spring_node_tsan SYSTEM PRIVATE ${MSS_GENERATED_INCLUDE}
                             ${catkin_INCLUDE_DIRS})
  target_link_libraries(mass_spring_node_tsan mss_core_tsan ${catkin_LIBRARIES} Threads::Threads)
endif()

# --- the check of the check: a deliberate race that the runs must report ------------------------
add_executable(tsan_canary tsan_canary.cpp)
target_link_libraries(tsan_canary OpenMP::OpenMP_CXX Threads::Threads)
