# The constitutive-model companion's programs (granum::odeint). Binaries land next to the other
# examples in ${CMAKE_BINARY_DIR}/examples.
foreach(program constitutive_model fit_constitutive_model)
  add_executable(${program} ${program}.cpp)
  target_link_libraries(${program} PRIVATE granum::odeint granum_warnings)
  # examples/common: the flag parser and the plotting helper shared with cyclic_pure_shear.
  target_include_directories(${program} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
  set_target_properties(${program} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/examples)
endforeach()
# fit_constitutive_model finds the overlay-plot script of the source tree by default.
target_compile_definitions(fit_constitutive_model PRIVATE
  GRANUM_PLOT_SCRIPT="${PROJECT_SOURCE_DIR}/scripts/plot_model.py")
