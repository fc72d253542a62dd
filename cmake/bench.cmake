# Benchmarks: built in the normal build, never run by the tests.
# Included from the top-level CMakeLists.txt after the core library:
#   include(cmake/bench.cmake OPTIONAL)
# Targets:
#   mss_bench_step    World::step, the limit probe and Bullet on the same cloth (Google Benchmark)
#   mss_bench_alloc   heap allocations per step (counting operator new)
#   mss_bench_memory  peak RSS of a 10^6-spring cloth
#   mss_vbd_convergence  vbd's sweeps against the Newton oracle of backward Euler, and its cost
# Run them with scripts/bench.sh, which writes docs/benchmarks.md.
# Optional: without Google Benchmark (Debian libbenchmark-dev) or Bullet (libbullet-dev) the rest
# of the package builds and the benchmarks are left out, said in one line.
find_package(benchmark QUIET)
if(NOT benchmark_FOUND)
  message(STATUS "${PROJECT_NAME}: benchmarks not built: Google Benchmark not found "
                 "(Debian: libbenchmark-dev)")
  return()
endif()
# Bullet: pkg-config `bullet` when pkg-config is there, else CMake's FindBullet module. Its
# headers are SYSTEM: our warnings-as-errors do not apply to them.
find_package(PkgConfig QUIET)
if(PKG_CONFIG_FOUND)
  pkg_check_modules(MSS_BULLET QUIET IMPORTED_TARGET bullet)
  set(MSS_BULLET_TARGET PkgConfig::MSS_BULLET)
else()
  find_package(Bullet QUIET)
  set(MSS_BULLET_FOUND ${BULLET_FOUND})
endif()
if(NOT MSS_BULLET_FOUND)
  message(STATUS "${PROJECT_NAME}: benchmarks not built: Bullet not found (Debian: libbullet-dev)")
  return()
endif()
if(NOT PKG_CONFIG_FOUND)
  add_library(mss_bullet INTERFACE)
  # catkin_lint warns that an INTERFACE include path outside the package is exported, but this
  # target is local to the build (catkin_package() does not export it; only the benchmarks link it).
  #catkin_lint: ignore_once external_interface_path
  target_include_directories(mss_bullet SYSTEM INTERFACE ${BULLET_INCLUDE_DIRS})
  target_link_libraries(mss_bullet INTERFACE ${BULLET_LIBRARIES})
  set(MSS_BULLET_TARGET mss_bullet)
endif()

# The limit probe's kernel is what this machine's vector units can do: scripts/bench.sh builds it
# with -march=native (MASS_SPRING_SIM_BENCH_NATIVE=ON). By default it has the package's flags, so
# that the default build (and the installed mss_bench_step) runs on every x86-64 CPU. It holds no
# Eigen type, so no layout that depends on -march crosses into code built with other flags.
#catkin_lint: ignore_once global_var_collision
option(MASS_SPRING_SIM_BENCH_NATIVE "Compile the benchmarks' limit probe with -march=native" OFF)
add_library(mss_bench_probe STATIC bench/probe_kernel.cpp)
target_compile_options(mss_bench_probe PRIVATE ${MSS_WARNINGS} -O3)
if(MASS_SPRING_SIM_BENCH_NATIVE)
  target_compile_options(mss_bench_probe PRIVATE -march=native)
endif()
# line_vector.h only (no Eigen, no core library).
target_include_directories(mss_bench_probe PRIVATE include src/core)

add_executable(mss_bench_step bench/bench_step.cpp bench/bullet_peer.cpp)
target_link_libraries(mss_bench_step mss_bench_probe mass_spring_core benchmark::benchmark
                      ${MSS_BULLET_TARGET})
target_compile_options(mss_bench_step PRIVATE ${MSS_WARNINGS})

add_executable(mss_bench_alloc bench/alloc_count.cpp)
target_link_libraries(mss_bench_alloc mass_spring_core)
target_compile_options(mss_bench_alloc PRIVATE ${MSS_WARNINGS})

add_executable(mss_bench_memory bench/peak_memory.cpp)
target_link_libraries(mss_bench_memory mass_spring_core)
target_compile_options(mss_bench_memory PRIVATE ${MSS_WARNINGS})

add_executable(mss_vbd_convergence bench/vbd_convergence.cpp src/tools/backward_euler.cpp)
target_include_directories(mss_vbd_convergence PRIVATE src/tools)
target_link_libraries(mss_vbd_convergence mass_spring_core)
target_compile_options(mss_vbd_convergence PRIVATE ${MSS_WARNINGS})

# Installed beside the batch runner, so that an installed package can be measured too
# (rosrun mass_spring_sim mss_bench_step); scripts/bench.sh runs the ones in devel.
install(TARGETS mss_bench_alloc mss_bench_memory mss_bench_step mss_vbd_convergence
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
