# Fails if an object file of one instruction-set level's kernels (CMakeLists.txt, mss_kernels_*)
# defines an external symbol outside the namespace mass_spring_sim::${NAMESPACE}: an inline
# function or template of a header (std::, Eigen) emitted there is compiled for that level, and
# the linker keeps one copy of it for every caller, so a CPU without the level could run it.
# Writes ${STAMP} when the objects pass.
#   cmake -DNM=nm -DNAMESPACE=isa_avx2 -DOBJECTS=a.o -DSTAMP=ok -P check_isa_objects.cmake
string(LENGTH "${NAMESPACE}" length)
set(prefix "_ZN15mass_spring_sim${length}${NAMESPACE}")
set(prefix_const "_ZNK15mass_spring_sim${length}${NAMESPACE}")
foreach(object ${OBJECTS})
  execute_process(COMMAND ${NM} --defined-only --extern-only ${object}
                  OUTPUT_VARIABLE symbols RESULT_VARIABLE failed)
  if(failed)
    message(FATAL_ERROR "${NM} failed on ${object}")
  endif()
  string(REPLACE "\n" ";" lines "${symbols}")
  foreach(line ${lines})
    string(REGEX REPLACE "^[0-9a-fA-F]* *[A-Za-z] " "" name "${line}")
    if(name STREQUAL "")
      continue()
    endif()
    string(FIND "${name}" "${prefix}" at)
    string(FIND "${name}" "${prefix_const}" at_const)
    if(NOT at EQUAL 0 AND NOT at_const EQUAL 0)
      message(FATAL_ERROR "${object} defines ${name} outside mass_spring_sim::${NAMESPACE}: keep "
                          "std:: and Eigen code out of src/core/fast_path/kernels.cpp (kernels.h)")
    endif()
  endforeach()
endforeach()
file(WRITE "${STAMP}" "ok\n")
