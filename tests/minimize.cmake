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
add_test(NAME granum_minimize_tests COMMAND granum_minimize_tests)
