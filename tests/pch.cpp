// Empty: gripfarm_test_pch exists to build the test suites' precompiled header (CMakeLists.txt).
