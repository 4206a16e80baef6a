# The constitutive-model companion (granum::odeint): one executable, its test files in one unity
# batch.
add_executable(granum_model_tests main.cpp test_model.cpp test_fit.cpp test_least_squares.cpp)
target_link_libraries(granum_model_tests PRIVATE granum::odeint doctest::doctest granum_warnings)
granum_unity_tests(granum_model_tests 3)
add_test(NAME granum_model_tests COMMAND granum_model_tests)
