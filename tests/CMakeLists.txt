find_package(doctest REQUIRED)
if(NOT GRANUM_WITH_JSON)
  message(FATAL_ERROR "granum's tests read and write JSON (io/json.hpp, the fit, the programs): "
                      "install nlohmann-json3-dev or configure with -DGRANUM_BUILD_TESTS=OFF")
endif()

# One executable for the core. The test files are compiled as unity batches (granum_unity_tests):
# each file instantiates the same kernels, and compiling them once per batch instead of once per
# file cuts the compile time of the test executables by about a third; each file keeps its
# helpers in a namespace of its own (granum_<file>) so that the batches compile.
function(granum_unity_tests target batch)
  set_target_properties(${target} PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE ${batch})
  get_target_property(sources ${target} SOURCES)
  foreach(source IN LISTS sources)
    if(source MATCHES "main\\.cpp$")
      set_source_files_properties(${source} TARGET_DIRECTORY ${target}
                                  PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
    endif()
  endforeach()
endfunction()

# The test of a doctest executable, without the cases that `skip` matches (doctest wildcards,
# comma-separated; empty: none).
function(granum_add_doctest target skip)
  set(arguments)
  if(skip)
    set(arguments "--test-case-exclude=${skip}")
  endif()
  add_test(NAME ${target} COMMAND ${target} ${arguments})
endfunction()

add_executable(granum_tests
  main.cpp
  test_concepts.cpp
  test_contact.cpp
  test_collision.cpp
  test_neighbor.cpp
  test_derivatives.cpp
  test_conservation.cpp
  test_errors.cpp
  test_prepare.cpp
  test_io.cpp
  test_lammps_data.cpp
  test_precision.cpp
  test_threads.cpp
  test_run.cpp
  test_checkpoint.cpp
  test_friction.cpp
)
target_link_libraries(granum_tests PRIVATE granum::granum doctest::doctest granum_warnings)
granum_unity_tests(granum_tests 8)
# GRANUM_TESTS_SKIP: doctest wildcards (comma-separated) of cases the granum_tests run skips. The
# sanitize preset skips the long repetitions of one code path (1e5 and 1e6 undamped steps, a
# full preparation, float against double over a sheared run): under ASan + UBSan they cost 90 %
# of the run and reach no code that the short cases do not.
set(GRANUM_TESTS_SKIP "" CACHE STRING "doctest test cases that the granum_tests run skips")
target_compile_definitions(granum_tests PRIVATE GRANUM_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
granum_add_doctest(granum_tests "${GRANUM_TESTS_SKIP}")

# The package as a consumer sees it: install into a scratch prefix, then build a small program
# with find_package(granum).
add_test(NAME consumer_install
  COMMAND ${CMAKE_COMMAND} --install ${CMAKE_BINARY_DIR} --prefix ${CMAKE_BINARY_DIR}/consumer-prefix)
add_test(NAME consumer_build
  COMMAND ${CMAKE_CTEST_COMMAND}
    --build-and-test ${CMAKE_CURRENT_SOURCE_DIR}/consumer ${CMAKE_BINARY_DIR}/consumer-build
    --build-generator ${CMAKE_GENERATOR}
    --build-options -DCMAKE_PREFIX_PATH=${CMAKE_BINARY_DIR}/consumer-prefix -DCMAKE_BUILD_TYPE=Release
    --test-command consumer)
set_tests_properties(consumer_install PROPERTIES FIXTURES_SETUP granum_installed)
set_tests_properties(consumer_build PROPERTIES FIXTURES_REQUIRED granum_installed)

if(GRANUM_WITH_ODEINT AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/model/CMakeLists.txt)
  add_subdirectory(model)
endif()

# Further targets, one fragment per component (minimisers, model, ...).
file(GLOB granum_fragments CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cmake)
foreach(fragment IN LISTS granum_fragments)
  include(${fragment})
endforeach()

# The main program, end to end at a CI-fast size.
if(GRANUM_BUILD_EXAMPLES)
  find_package(Python3 COMPONENTS Interpreter REQUIRED)
  add_test(NAME cyclic_pure_shear_program
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/programs/check_cyclic_pure_shear.py
            $<TARGET_FILE:cyclic_pure_shear> ${CMAKE_CURRENT_BINARY_DIR}/program-runs)
  add_test(NAME cyclic_pure_shear_restart
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/programs/check_restart.py
            $<TARGET_FILE:cyclic_pure_shear> ${CMAKE_CURRENT_BINARY_DIR}/restart-runs)
  # the figure-3 study tool at 60 disks (a few seconds); skipped without numpy and matplotlib
  # and the model fit of a study's run (figure3_fit.py), when fit_constitutive_model is built
  set(granum_figure3_fit)
  if(TARGET fit_constitutive_model)
    set(granum_figure3_fit ${PROJECT_SOURCE_DIR}/benchmarks/studies/figure3_fit.py
                           $<TARGET_FILE:fit_constitutive_model>)
  endif()
  add_test(NAME figure3_study_smoke
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/programs/check_figure3.py
            $<TARGET_FILE:cyclic_pure_shear> ${PROJECT_SOURCE_DIR}/benchmarks/studies/figure3.py
            ${CMAKE_CURRENT_BINARY_DIR}/figure3-smoke ${granum_figure3_fit})
  set_tests_properties(figure3_study_smoke PROPERTIES SKIP_RETURN_CODE 77)
endif()

# LAMMPS reads granum's data files and granum reads LAMMPS's, when LAMMPS is installed.
find_program(GRANUM_LAMMPS NAMES lmp lmp_serial)
if(GRANUM_BUILD_EXAMPLES AND TARGET convert_packing AND GRANUM_LAMMPS)
  add_test(NAME lammps_round_trip
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/programs/check_lammps_round_trip.py
            $<TARGET_FILE:convert_packing> ${GRANUM_LAMMPS} ${CMAKE_CURRENT_SOURCE_DIR}/data
            ${CMAKE_CURRENT_BINARY_DIR}/lammps-round-trip)
elseif(NOT GRANUM_LAMMPS)
  message(STATUS "granum: LAMMPS (lmp) not found: the LAMMPS round-trip test is not run")
endif()

# The frictional column settles and the wall carries its weight (the program checks it).
if(GRANUM_BUILD_EXAMPLES AND TARGET settling_column)
  add_test(NAME settling_column_program
    COMMAND $<TARGET_FILE:settling_column> 500 ${CMAKE_CURRENT_BINARY_DIR}/settling-column)
endif()
