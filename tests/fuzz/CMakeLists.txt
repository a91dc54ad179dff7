# Fuzz harnesses, one per parser (docs/testing.md). With GRIPFARM_FUZZ=ON (clang) each is a
# libFuzzer binary; in every other build each replays its committed corpus (corpus/<name>/) as a
# ctest test, so a saved crash stays a regression test.
set(GRIPFARM_FUZZ_CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus)

function(gripfarm_fuzz_harness name)
  if(GRIPFARM_FUZZ)
    add_executable(${name}_fuzz ${name}_fuzz.cpp)
    target_link_options(${name}_fuzz PRIVATE -fsanitize=fuzzer)
  else()
    add_executable(${name}_fuzz ${name}_fuzz.cpp replay_main.cpp)
    add_test(NAME fuzz_corpus.${name} COMMAND ${name}_fuzz ${GRIPFARM_FUZZ_CORPUS}/${name})
    set_tests_properties(fuzz_corpus.${name} PROPERTIES LABELS unit)
  endif()
  target_link_libraries(${name}_fuzz PRIVATE ${ARGN} gripfarm_warnings)
  gripfarm_reuse_pch(${name}_fuzz)
endfunction()

gripfarm_fuzz_harness(protocol gripfarm_common)
gripfarm_fuzz_harness(scenario gripfarm_common)
if(TARGET gripfarm_coordinator)
  gripfarm_fuzz_harness(journal gripfarm_coordinator)
endif()
