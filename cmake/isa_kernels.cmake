# The hot kernels once per instruction-set level (src/core/fast_path/kernels.h): one OBJECT
# library per level, <prefix>_<level>, compiled from src/core/fast_path/kernels.cpp for that
# level in its own namespace (MSS_ISA_NS = isa_<level>); `out` gets their objects, in the order
# baseline, avx2, avx512, and `levels` the level names. Used by CMakeLists.txt and the sanitizer
# builds (fuzz/CMakeLists.txt, fuzz/tsan/CMakeLists.txt), which link the objects into their core.
set(MSS_ISA_LEVELS baseline avx2 avx512)
set(MSS_ISA_MARCH_baseline x86-64-v2)
set(MSS_ISA_MARCH_avx2 x86-64-v3)
# The top level's target; scripts/bench.sh's build for this CPU alone sets it to native (the
# dispatch's cost, docs/benchmarks.md). Never native in a package that others run.
#catkin_lint: ignore_once global_var_collision
set(MASS_SPRING_SIM_AVX512_MARCH x86-64-v4 CACHE STRING "-march of the avx512 kernels")
set(MSS_ISA_MARCH_avx512 ${MASS_SPRING_SIM_AVX512_MARCH})
function(mss_isa_kernels prefix root out)
  set(objects)
  foreach(level ${MSS_ISA_LEVELS})
    add_library(${prefix}_${level} OBJECT ${root}/src/core/fast_path/kernels.cpp)
    set_target_properties(${prefix}_${level} PROPERTIES POSITION_INDEPENDENT_CODE ON)
    target_include_directories(${prefix}_${level} PRIVATE ${root}/include ${root}/src/core)
    target_include_directories(${prefix}_${level} SYSTEM PRIVATE ${EIGEN3_INCLUDE_DIR})
    target_compile_definitions(${prefix}_${level} PRIVATE MSS_ISA_NS=isa_${level})
    target_compile_options(${prefix}_${level} PRIVATE -march=${MSS_ISA_MARCH_${level}})
    list(APPEND objects $<TARGET_OBJECTS:${prefix}_${level}>)
  endforeach()
  set(${out} ${objects} PARENT_SCOPE)
endfunction()

# test_abi.cpp's two copies of test/core/abi_layout.cpp, the package's flags and
# -march=x86-64-v4, as OBJECT libraries <prefix>_default and <prefix>_avx512 that take their
# include paths from `core`; `out` gets their objects.
function(mss_abi_layouts prefix root core out)
  add_library(${prefix}_default OBJECT ${root}/test/core/abi_layout.cpp)
  target_compile_definitions(${prefix}_default PRIVATE ABI_LAYOUT_FN=abi_layout_default)
  add_library(${prefix}_avx512 OBJECT ${root}/test/core/abi_layout.cpp)
  target_compile_definitions(${prefix}_avx512 PRIVATE ABI_LAYOUT_FN=abi_layout_avx512)
  target_compile_options(${prefix}_avx512 PRIVATE -march=x86-64-v4)
  foreach(abi ${prefix}_default ${prefix}_avx512)
    target_link_libraries(${abi} PRIVATE ${core})
  endforeach()
  set(${out} $<TARGET_OBJECTS:${prefix}_default> $<TARGET_OBJECTS:${prefix}_avx512> PARENT_SCOPE)
endfunction()
