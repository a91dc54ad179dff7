# The deploy scripts tested for real (docs: deploy/README.md). Each skips (exit 77) with a message
# where the machine cannot run it (not root, SLURM or systemd-analyze missing).
set(dir ${CMAKE_CURRENT_SOURCE_DIR})
add_test(NAME deploy_slurm COMMAND bash ${dir}/slurm_test.sh $<TARGET_FILE:gripfarm> ${PROJECT_SOURCE_DIR})
set_tests_properties(deploy_slurm PROPERTIES SKIP_RETURN_CODE 77 LABELS integration TIMEOUT 300)
find_program(GRIPFARM_DEPLOY_PYTHON3 NAMES python3 HINTS /usr/bin DOC "Python 3, for tests/deploy")
if(GRIPFARM_DEPLOY_PYTHON3)
  add_test(NAME deploy_systemd COMMAND ${GRIPFARM_DEPLOY_PYTHON3} ${dir}/systemd_test.py $<TARGET_FILE:gripfarm> ${PROJECT_SOURCE_DIR})
else()
  add_test(NAME deploy_systemd COMMAND sh -c "echo 'SKIPPED: python3 not found'; exit 77")
endif()
set_tests_properties(deploy_systemd PROPERTIES SKIP_RETURN_CODE 77 LABELS integration TIMEOUT 240)
add_test(NAME deploy_install COMMAND bash ${dir}/install_test.sh $<TARGET_FILE:gripfarm> ${PROJECT_SOURCE_DIR})
set_tests_properties(deploy_install PROPERTIES SKIP_RETURN_CODE 77 LABELS integration TIMEOUT 120)
