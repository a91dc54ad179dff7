# Runs with real processes (docs/security.md): forging workers caught by the plausibility rule,
# and a multi-host farm in network namespaces. Skipped (exit 77) where the machine cannot: no
# python3 with pyzmq; for the namespaces, not root or no `ip`.
find_program(GRIPFARM_SECURITY_PYTHON3 NAMES python3 HINTS /usr/bin DOC "Python 3 with pyzmq")
set(dir ${CMAKE_CURRENT_SOURCE_DIR})
set(gripfarm $<TARGET_FILE:gripfarm>)
if(GRIPFARM_SECURITY_PYTHON3)
  add_test(NAME security_forging_gripper
           COMMAND ${GRIPFARM_SECURITY_PYTHON3} ${dir}/forging_run.py ${gripfarm}
                   ${PROJECT_SOURCE_DIR}/scenarios/sphere.json zero,consistent
                   --set ga.population_size=12 --set ga.generations=5)
  add_test(NAME security_forging_analytic
           COMMAND ${GRIPFARM_SECURITY_PYTHON3} ${dir}/forging_run.py ${gripfarm}
                   ${dir}/scenarios/rastrigin_small.json negative,zero)
else()
  foreach(name security_forging_gripper security_forging_analytic)
    add_test(NAME ${name} COMMAND sh -c "echo 'SKIPPED: python3 not found'; exit 77")
  endforeach()
endif()
add_test(NAME security_multihost_netns
         COMMAND bash ${dir}/multihost_netns.sh ${gripfarm} ${dir}/scenarios/synthetic_netns.json
                 ${dir}/forging_worker.py)
set_tests_properties(security_forging_gripper security_forging_analytic security_multihost_netns
                     PROPERTIES SKIP_RETURN_CODE 77 LABELS integration TIMEOUT 180)
# --verify-share: a forger whose lies pass the plausibility rule's tolerance (analytic value
# times 1 + 1e-10) is caught by re-evaluation on two honest workers.
if(GRIPFARM_SECURITY_PYTHON3)
  add_test(NAME security_verify_share
           COMMAND ${GRIPFARM_SECURITY_PYTHON3} ${dir}/forging_run.py ${gripfarm}
                   ${dir}/scenarios/rastrigin_small.json nudge)
else()
  add_test(NAME security_verify_share COMMAND sh -c "echo 'SKIPPED: python3 not found'; exit 77")
endif()
set_tests_properties(security_verify_share PROPERTIES SKIP_RETURN_CODE 77 LABELS integration TIMEOUT 180)
# A caught liar is undone: a listed liar whose results are true simulations, after 8 honest ones
# (its probation), with a better fitness (times 0.9 on the gripper; on the analytic workload,
# where the rule recomputes the value, times 1 + 1e-10) joins first with --verify-share; its
# accepted results are withdrawn and the run, and two resumes of it, equal the honest run.
if(GRIPFARM_SECURITY_PYTHON3)
  add_test(NAME security_withdrawal_gripper
           COMMAND ${GRIPFARM_SECURITY_PYTHON3} ${dir}/withdrawal_run.py ${gripfarm}
                   ${PROJECT_SOURCE_DIR}/scenarios/sphere.json 0.3 0.9 8
                   --set ga.population_size=20 --set ga.generations=4)
  add_test(NAME security_withdrawal_analytic
           COMMAND ${GRIPFARM_SECURITY_PYTHON3} ${dir}/withdrawal_run.py ${gripfarm}
                   ${dir}/scenarios/rastrigin_small.json 0.5 1.0000000001 8)
else()
  foreach(name security_withdrawal_gripper security_withdrawal_analytic)
    add_test(NAME ${name} COMMAND sh -c "echo 'SKIPPED: python3 not found'; exit 77")
  endforeach()
endif()
set_tests_properties(security_withdrawal_gripper security_withdrawal_analytic
                     PROPERTIES SKIP_RETURN_CODE 77 LABELS integration TIMEOUT 240)
# Probation: with a share too small to matter, a liar lying from its first answer is still caught
# by its first 8 answers being re-evaluated, and the lies of that message accepted before are
# withdrawn.
if(GRIPFARM_SECURITY_PYTHON3)
  add_test(NAME security_withdrawal_probation
           COMMAND ${GRIPFARM_SECURITY_PYTHON3} ${dir}/withdrawal_run.py ${gripfarm}
                   ${dir}/scenarios/rastrigin_small.json 0.000001 1.0000000001 0)
else()
  add_test(NAME security_withdrawal_probation COMMAND sh -c "echo 'SKIPPED: python3 not found'; exit 77")
endif()
set_tests_properties(security_withdrawal_probation PROPERTIES SKIP_RETURN_CODE 77 LABELS integration TIMEOUT 240)
# Before authentication (tests/security/preauth_run.py): idle connections, descriptors, large
# hellos, random keys, hello storms and a chosen routing id against a coordinator on loopback
# serving an honest worker.
foreach(attack idle fds hellos keys hellostorm routing-id)
  string(REPLACE "-" "_" name "security_preauth_${attack}")
  if(GRIPFARM_SECURITY_PYTHON3)
    add_test(NAME ${name} COMMAND ${GRIPFARM_SECURITY_PYTHON3} ${dir}/preauth_run.py ${gripfarm}
                                  ${attack})
  else()
    add_test(NAME ${name} COMMAND sh -c "echo 'SKIPPED: python3 not found'; exit 77")
  endif()
  set_tests_properties(${name} PROPERTIES SKIP_RETURN_CODE 77 LABELS integration TIMEOUT 180)
endforeach()
