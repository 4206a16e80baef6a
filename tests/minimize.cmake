# Static solvers: one doctest executable, its files in two unity batches.
add_executable(granum_minimize_tests
  minimize/main.cpp
  minimize/test_hessian.cpp
  minimize/test_minimizers.cpp
  minimize/test_aqs.cpp
  minimize/test_3d.cpp
  minimize/test_aqs_restart.cpp
  minimize/test_preconditioner.cpp
  minimize/test_friction_statics.cpp
)
target_link_libraries(granum_minimize_tests PRIVATE granum::granum doctest::doctest granum_warnings)
granum_unity_tests(granum_minimize_tests 4)
# GRANUM_MINIMIZE_TESTS_SKIP: as GRANUM_TESTS_SKIP, for this executable's run.
set(GRANUM_MINIMIZE_TESTS_SKIP "" CACHE STRING
    "doctest test cases that the granum_minimize_tests run skips")
granum_add_doctest(granum_minimize_tests "${GRANUM_MINIMIZE_TESTS_SKIP}")
