cmake_minimum_required(VERSION 3.10)
project(mass_spring_sim)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
# Our own code builds with warnings as errors.
# (-Wmaybe-uninitialized stays a warning: GCC 12 reports false positives inside its own AVX-512
# intrinsics as Eigen uses them.)
set(MSS_WARNINGS -Wall -Wextra -Wpedantic -Werror -Wno-error=maybe-uninitialized)
# No -march flag: the package runs on every x86-64 CPU, and nothing of its build settings reaches
# the packages that use it. Only the hot kernels are compiled for more (the instruction-set
# levels below, chosen at run time, isa.h). -ffp-contract=off: no multiply-add contraction, which
# one level has and another lacks, so every level (and a build with any -march) keeps the same
# bits. -fno-math-errno lets sqrt vectorise.
add_compile_options(-fno-math-errno -ffp-contract=off)

find_package(catkin REQUIRED COMPONENTS
  diagnostic_msgs diagnostic_updater dynamic_reconfigure geometry_msgs interactive_markers
  message_generation rosbag roscpp std_msgs std_srvs tf2 tf2_ros visualization_msgs)
find_package(Eigen3 REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(OpenMP REQUIRED)

file(GLOB MSS_MSG_FILES CONFIGURE_DEPENDS RELATIVE ${PROJECT_SOURCE_DIR}/msg ${PROJECT_SOURCE_DIR}/msg/*.msg)
file(GLOB MSS_SRV_FILES CONFIGURE_DEPENDS RELATIVE ${PROJECT_SOURCE_DIR}/srv ${PROJECT_SOURCE_DIR}/srv/*.srv)
if(MSS_MSG_FILES)
  add_message_files(FILES ${MSS_MSG_FILES})
endif()
if(MSS_SRV_FILES)
  add_service_files(FILES ${MSS_SRV_FILES})
endif()
if(MSS_MSG_FILES OR MSS_SRV_FILES)
  generate_messages(DEPENDENCIES geometry_msgs std_msgs)
endif()

# Live tuning (dynamic_reconfigure): ~tuning and ~tuning/<body>. Must come before catkin_package.
generate_dynamic_reconfigure_options(cfg/Tuning.cfg cfg/BodyTuning.cfg)

catkin_package(
  INCLUDE_DIRS include
  LIBRARIES mass_spring_core
  CATKIN_DEPENDS diagnostic_msgs diagnostic_updater dynamic_reconfigure geometry_msgs
                 interactive_markers message_runtime rosbag roscpp std_msgs std_srvs tf2 tf2_ros
                 visualization_msgs
  DEPENDS EIGEN3)

# --- the hot kernels, once per instruction-set level (src/core/fast_path/kernels.h) ----------
# Each copy in its own namespace (MSS_ISA_NS) with its own -march; isa.cpp chooses one at run
# time. cmake/check_isa_objects.cmake fails the build if a copy defines a symbol outside its
# namespace (an inline function of a header, compiled for this level, that the linker could
# pick for every caller).
include(cmake/isa_kernels.cmake)
mss_isa_kernels(mss_kernels ${PROJECT_SOURCE_DIR} MSS_ISA_OBJECTS)
set(MSS_ISA_CHECKS)
foreach(level ${MSS_ISA_LEVELS})
  target_compile_options(mss_kernels_${level} PRIVATE ${MSS_WARNINGS})
  set(stamp ${CMAKE_CURRENT_BINARY_DIR}/mss_kernels_${level}.checked)
  add_custom_command(OUTPUT ${stamp}
    COMMAND ${CMAKE_COMMAND} -DNM=${CMAKE_NM} -DNAMESPACE=isa_${level}
            -DOBJECTS=$<TARGET_OBJECTS:mss_kernels_${level}> -DSTAMP=${stamp}
            -P ${PROJECT_SOURCE_DIR}/cmake/check_isa_objects.cmake
    DEPENDS mss_kernels_${level} $<TARGET_OBJECTS:mss_kernels_${level}>
            ${PROJECT_SOURCE_DIR}/cmake/check_isa_objects.cmake
    COMMENT "Checking the symbols of the ${level} kernels" VERBATIM)
  list(APPEND MSS_ISA_CHECKS ${stamp})
endforeach()
add_custom_target(mss_check_isa_objects ALL DEPENDS ${MSS_ISA_CHECKS})

# --- core: the physics, Eigen and yaml-cpp only, no ROS header -------------------------------
add_library(mass_spring_core
  ${MSS_ISA_OBJECTS}
  src/core/build_mesh.cpp
  src/core/builders.cpp
  src/core/central_difference.cpp
  src/core/checks.cpp
  src/core/command.cpp
  src/core/fast_path/grid_kernel.cpp
  src/core/fast_path/isa.cpp
  src/core/fast_path/lattice_kernel.cpp
  src/core/fast_path/thread_choice.cpp
  src/core/forces.cpp
  src/core/integrator.cpp
  src/core/integrators/implicit_euler.cpp
  src/core/integrators/multigrid.cpp
  src/core/integrators/projective_dynamics.cpp
  src/core/integrators/rk4.cpp
  src/core/integrators/symplectic_euler.cpp
  src/core/integrators/velocity_verlet.cpp
  src/core/integrators/vertex_block_descent.cpp
  src/core/mesh_io.cpp
  src/core/model.cpp
  src/core/modes.cpp
  src/core/scene.cpp
  src/core/session.cpp
  src/core/session_replay.cpp
  src/core/settings.cpp
  src/core/stability.cpp
  src/core/stages/blowup.cpp
  src/core/stages/body_contact.cpp
  src/core/stages/contact.cpp
  src/core/stages/contact_point.cpp
  src/core/stages/reactions.cpp
  src/core/stages/tearing.cpp
  src/core/state_file.cpp
  src/core/world.cpp
  src/core/world_state.cpp)
target_include_directories(mass_spring_core PUBLIC include)
# The core's internals (fast_path/, stages/, integrators/) are not installed; its tests and
# benchmarks reach them through this directory.
target_include_directories(mass_spring_core PRIVATE src/core)
target_include_directories(mass_spring_core SYSTEM PUBLIC ${EIGEN3_INCLUDE_DIR})
target_link_libraries(mass_spring_core PUBLIC yaml-cpp OpenMP::OpenMP_CXX)
target_compile_options(mass_spring_core PRIVATE ${MSS_WARNINGS})

# --- tools: batch runner ----------------------------------------------------------------------
add_executable(mass_spring_run src/tools/mass_spring_run.cpp src/tools/run_options.cpp)
target_include_directories(mass_spring_run PRIVATE src/tools)
target_link_libraries(mass_spring_run mass_spring_core)
target_compile_options(mass_spring_run PRIVATE ${MSS_WARNINGS})

# The trade study's problems and checks, shared by the tool and test_core (test_trade_study.cpp).
add_library(mass_spring_trade_study STATIC src/tools/trade_study.cpp)
target_include_directories(mass_spring_trade_study PUBLIC src/tools)
target_link_libraries(mass_spring_trade_study PUBLIC mass_spring_core)
target_compile_options(mass_spring_trade_study PRIVATE ${MSS_WARNINGS})

add_executable(mass_spring_trade src/tools/mass_spring_trade.cpp)
target_link_libraries(mass_spring_trade mass_spring_trade_study)
target_compile_options(mass_spring_trade PRIVATE ${MSS_WARNINGS})

# --- benchmarks (bench/, run by scripts/bench.sh, never by the tests; optional) --------------
#catkin_lint: ignore_once global_var_collision
option(MASS_SPRING_SIM_BENCHMARKS "Build the benchmarks when Google Benchmark and Bullet are found"
       ON)
if(MASS_SPRING_SIM_BENCHMARKS)
  include(cmake/bench.cmake OPTIONAL)
endif()

# --- ROS layer: translation only (parameters and commands in, messages out) ------------------
#catkin_lint: ignore_once global_var_collision
option(MASS_SPRING_SIM_WITH_ROS "Build the ROS layer (node, interaction); OFF builds the core alone"
       ON)
if(MASS_SPRING_SIM_WITH_ROS)
  include(cmake/ros_layer.cmake OPTIONAL)
endif()

# --- tests --------------------------------------------------------------------------------------
if(CATKIN_ENABLE_TESTING)
  # test_abi.cpp: the public types' layout seen with the package's flags and with AVX-512.
  mss_abi_layouts(mss_abi ${PROJECT_SOURCE_DIR} mass_spring_core MSS_ABI_OBJECTS)
  target_compile_options(mss_abi_default PRIVATE ${MSS_WARNINGS})
  target_compile_options(mss_abi_avx512 PRIVATE ${MSS_WARNINGS})
  set(stamp ${CMAKE_CURRENT_BINARY_DIR}/mss_abi_avx512.checked)
  add_custom_command(OUTPUT ${stamp}
    COMMAND ${CMAKE_COMMAND} -DNM=${CMAKE_NM} -DNAMESPACE=test
            -DOBJECTS=$<TARGET_OBJECTS:mss_abi_avx512> -DSTAMP=${stamp}
            -P ${PROJECT_SOURCE_DIR}/cmake/check_isa_objects.cmake
    DEPENDS mss_abi_avx512 $<TARGET_OBJECTS:mss_abi_avx512>
            ${PROJECT_SOURCE_DIR}/cmake/check_isa_objects.cmake
    COMMENT "Checking the symbols of the AVX-512 layout probe" VERBATIM)
  add_custom_target(mss_check_abi_objects DEPENDS ${stamp})
  catkin_add_gtest(test_core
    ${MSS_ABI_OBJECTS}
    test/core/test_abi.cpp
    test/core/test_builders.cpp
    test/core/test_physics.cpp
    test/core/test_stability.cpp
    test/core/test_world.cpp
    test/core/test_scene.cpp
    test/core/test_runner.cpp
    test/core/test_integrators.cpp
    test/core/test_extremes.cpp
    test/core/test_fuzz_regressions.cpp
    test/core/test_surgical.cpp
    test/core/test_replay.cpp
    test/core/test_materials.cpp
    test/core/test_fast_path.cpp
    test/core/test_lattice_path.cpp
    test/core/test_thread_choice.cpp
    test/core/test_vbd.cpp
    test/core/test_trade_study.cpp
    test/core/test_recorded_bits.cpp
    test/core/test_session.cpp
    test/core/test_contact.cpp
    test/core/test_contact_surface.cpp
    src/tools/backward_euler.cpp
    test/core/alloc_counter.cpp
    test/core/main.cpp)
  if(TARGET test_core)
    target_link_libraries(test_core mass_spring_core mass_spring_trade_study)
    target_include_directories(test_core PRIVATE src/tools src/core)
    target_compile_options(test_core PRIVATE ${MSS_WARNINGS})
    target_compile_definitions(test_core PRIVATE
      MSS_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
      MSS_RUNNER="$<TARGET_FILE:mass_spring_run>")
    add_dependencies(test_core mass_spring_run mss_check_abi_objects)
  endif()
  if(MASS_SPRING_SIM_WITH_ROS)
    include(cmake/ros_tests.cmake OPTIONAL)
  endif()
endif()

# Every executable file outside test/ is a tool of the checkout (scripts/, bench/report.py): they
# work on the source tree (.ws/, docs/, output/) and are not installed. catkin_lint reports this
# check for the whole package only (it runs after the last command, so ignore_once cannot reach
# it); scripts/catkin_lint.sh lists what it ignored and fails if an ignored file lies outside
# scripts/ and bench/, so a node script elsewhere that is not installed is still caught.
#catkin_lint: ignore uninstalled_script
install(TARGETS mass_spring_core mass_spring_run mass_spring_trade
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
# The sweep tool runs the batch runner beside it (rosrun mass_spring_sim mass_spring_sweep).
catkin_install_python(PROGRAMS src/tools/mass_spring_sweep
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(DIRECTORY include/${PROJECT_NAME}/ DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION})
install(DIRECTORY config launch DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
