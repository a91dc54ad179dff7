# A second worker in Python, written from docs/protocol.md alone: its runs must equal the C++
# worker's bit for bit, and its scenario hash the C++ one. Skipped (exit 77) without python3 and
# pyzmq (Debian: python3-zmq, for /usr/bin/python3).
find_program(GRIPFARM_PYTHON3 NAMES python3 HINTS /usr/bin DOC "Python 3 with pyzmq, for tests/python_worker")

add_executable(print_scenario_hash print_scenario_hash.cpp)
target_link_libraries(print_scenario_hash PRIVATE gripfarm_common gripfarm_warnings)
gripfarm_reuse_pch(print_scenario_hash)

set(dir ${CMAKE_CURRENT_SOURCE_DIR})
set(gripfarm $<TARGET_FILE:gripfarm>)
file(GLOB bundled_scenarios ${PROJECT_SOURCE_DIR}/scenarios/*.json)
list(JOIN bundled_scenarios "|" bundled_scenarios)
set(tests
  "python_worker_hash|${dir}/check_hash.py|$<TARGET_FILE:print_scenario_hash>|${bundled_scenarios}"
  # The sphere gripper through `gripfarm eval`: a GA small enough for a few seconds per run.
  "python_worker_gripper|${dir}/compare_runs.py|${gripfarm}|${PROJECT_SOURCE_DIR}/scenarios/sphere.json|--set|ga.population_size=12|--set|ga.generations=5"
  # Analytic with injected crashes and hangs: the fault rule decides the same jobs.
  "python_worker_analytic|${dir}/compare_runs.py|${gripfarm}|${dir}/scenarios/rastrigin_faults.json"
  # A protocol-1 Python worker (version-1 hash): refused by default, served with --allow-old-protocol.
  "python_worker_protocol1|${dir}/compare_runs.py|${gripfarm}|${dir}/scenarios/rosenbrock_synthetic.json|--python-protocol|1"
)
foreach(spec IN LISTS tests)
  string(REPLACE "|" ";" spec "${spec}")
  list(POP_FRONT spec name script)
  if(GRIPFARM_PYTHON3)
    add_test(NAME ${name} COMMAND ${GRIPFARM_PYTHON3} ${script} ${spec})
  else()
    add_test(NAME ${name} COMMAND sh -c "echo 'SKIPPED: python3 not found'; exit 77")
  endif()
  set_tests_properties(${name} PROPERTIES SKIP_RETURN_CODE 77 LABELS integration TIMEOUT 240)
endforeach()
