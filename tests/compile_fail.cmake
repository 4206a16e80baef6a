# Compile-fail tests: small programs that must not compile, each a target outside `all`; the test
# builds it and passes when the compiler's output carries the library's message for the mistake.
function(granum_compile_fail name message)
  add_executable(compile_fail_${name} EXCLUDE_FROM_ALL ${CMAKE_CURRENT_SOURCE_DIR}/compile_fail/${name}.cpp)
  target_link_libraries(compile_fail_${name} PRIVATE granum::granum)
  add_test(NAME compile_fail_${name}
    COMMAND ${CMAKE_COMMAND} --build ${CMAKE_BINARY_DIR} --target compile_fail_${name} --config $<CONFIG>)
  set_tests_properties(compile_fail_${name} PROPERTIES
    PASS_REGULAR_EXPRESSION "${message}" RESOURCE_LOCK granum_build_tree LABELS compile_fail)
endfunction()

granum_compile_fail(stepper_system "the system has no prepare\\(p\\)")
granum_compile_fail(minimizer_hessian "this minimiser uses Hessian-vector products")
granum_compile_fail(observer_signature "an observer is called as obs\\(const System&, const Particles&, const step_info&\\)")
granum_compile_fail(minimizer_friction "the system is frictional")
