cmake_minimum_required(VERSION 3.23)
# The version is written once, in include/granum/version.hpp.
file(STRINGS include/granum/version.hpp granum_version_lines REGEX "^#define GRANUM_VERSION_")
foreach(part MAJOR MINOR PATCH)
  string(REGEX REPLACE ".*GRANUM_VERSION_${part} ([0-9]+).*" "\\1" granum_version_${part}
         "${granum_version_lines}")
endforeach()
project(granum VERSION ${granum_version_MAJOR}.${granum_version_MINOR}.${granum_version_PATCH}
        LANGUAGES CXX
        DESCRIPTION "Header-only C++20 discrete particle simulation of granular materials")

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)
find_package(OpenMP COMPONENTS CXX)
# JSON files (granum/io/json.hpp: summaries, moduli, fits, read back by fits and restarts).
find_package(nlohmann_json 3.10 QUIET)
if(nlohmann_json_FOUND)
  set(GRANUM_WITH_JSON ON)
else()
  set(GRANUM_WITH_JSON OFF)
  message(STATUS "granum: nlohmann-json not found (Debian: nlohmann-json3-dev): granum/io/json.hpp "
                 "and the model fit's reading of moduli.json are unavailable; the tests and the "
                 "programs that write JSON are not built")
endif()

# --- granum::granum: the library (Eigen, threads; OpenMP simd when available) ---------------
add_library(granum INTERFACE)
add_library(granum::granum ALIAS granum)
target_compile_features(granum INTERFACE cxx_std_20)
target_include_directories(granum INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(granum INTERFACE Eigen3::Eigen Threads::Threads)
if(OpenMP_CXX_FOUND)
  target_link_libraries(granum INTERFACE OpenMP::OpenMP_CXX)
endif()
if(GRANUM_WITH_JSON)
  target_link_libraries(granum INTERFACE nlohmann_json::nlohmann_json)
endif()

# --- granum::odeint: the constitutive-model companion (Boost.Odeint headers) -----------------
find_package(Boost 1.74)
set(granum_targets granum)
if(Boost_FOUND)
  add_library(granum_odeint INTERFACE)
  add_library(granum::odeint ALIAS granum_odeint)
  set_target_properties(granum_odeint PROPERTIES EXPORT_NAME odeint)
  target_link_libraries(granum_odeint INTERFACE granum Boost::headers)
  list(APPEND granum_targets granum_odeint)
  set(GRANUM_WITH_ODEINT ON)
else()
  set(GRANUM_WITH_ODEINT OFF)
  message(STATUS "granum: Boost headers not found, granum::odeint is not built")
endif()

# --- install + export -------------------------------------------------------------------------
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS ${granum_targets} EXPORT granumTargets)
set(granum_cmake_dir ${CMAKE_INSTALL_DATADIR}/cmake/granum)
install(EXPORT granumTargets NAMESPACE granum:: DESTINATION ${granum_cmake_dir})
configure_package_config_file(cmake/granumConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/granumConfig.cmake INSTALL_DESTINATION ${granum_cmake_dir})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/granumConfigVersion.cmake
  COMPATIBILITY SameMinorVersion ARCH_INDEPENDENT)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/granumConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/granumConfigVersion.cmake
        DESTINATION ${granum_cmake_dir})

# --- tests, examples, benchmarks: only for the top-level project -----------------------------
if(PROJECT_IS_TOP_LEVEL)
  option(GRANUM_BUILD_TESTS "Build granum's tests" ON)
  option(GRANUM_BUILD_EXAMPLES "Build granum's example programs" ON)
  option(GRANUM_BUILD_BENCHMARKS "Build granum's benchmarks" ON)
  option(GRANUM_FUZZ "Build the libFuzzer targets of the readers (Clang only)" OFF)
  find_program(GRANUM_CCACHE ccache)
  if(GRANUM_CCACHE)
    set(CMAKE_CXX_COMPILER_LAUNCHER ${GRANUM_CCACHE})
  endif()
  if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
    set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
  endif()
  # The project's own programs, tests and benchmarks are built for the machine they run on; the
  # installed granum::granum target carries no such flag: downstream users choose their own.
  option(GRANUM_NATIVE "Build granum's examples, tests and benchmarks with -march=native" ON)
  if(GRANUM_NATIVE)
    include(CheckCXXCompilerFlag)
    check_cxx_compiler_flag(-march=native GRANUM_HAVE_MARCH_NATIVE)
    if(GRANUM_HAVE_MARCH_NATIVE)
      add_compile_options(-march=native)
    else()
      message(STATUS "granum: the compiler does not take -march=native; GRANUM_NATIVE has no effect")
    endif()
  endif()
  # The pair kernel's vectorised form needs a square root that sets no errno (GRANUM_VECTOR_PAIRS
  # in particle_system.hpp); granum never reads errno. Like -march=native, not passed to consumers.
  add_compile_options(-fno-math-errno)
  add_library(granum_warnings INTERFACE)
  target_compile_options(granum_warnings INTERFACE -Wall -Wextra -Wpedantic
    "$<$<AND:$<CXX_COMPILER_ID:GNU>,$<VERSION_LESS:$<CXX_COMPILER_VERSION>,13>>:-Wno-restrict;-Wno-maybe-uninitialized>")  # GCC 12 false positives in std::string and in its AVX-512 intrinsics
  if(GRANUM_BUILD_EXAMPLES)
    add_subdirectory(examples)
  endif()
  if(GRANUM_BUILD_TESTS)
    enable_testing()
    add_subdirectory(tests)
  endif()
  if(GRANUM_BUILD_BENCHMARKS)
    add_subdirectory(benchmarks)
  endif()
  # API reference from the header comments (Doxygen); not part of the default build.
  find_package(Doxygen QUIET)
  find_package(Python3 COMPONENTS Interpreter)
  if(DOXYGEN_FOUND AND Python3_Interpreter_FOUND)
    set(GRANUM_DOCS_OUTPUT ${CMAKE_BINARY_DIR}/docs/api)
    configure_file(docs/api/Doxyfile.in ${CMAKE_BINARY_DIR}/docs/Doxyfile @ONLY)
    add_custom_target(docs
      COMMAND ${CMAKE_COMMAND} -E make_directory ${GRANUM_DOCS_OUTPUT}
      COMMAND Doxygen::doxygen ${CMAKE_BINARY_DIR}/docs/Doxyfile
      COMMENT "granum API reference: ${GRANUM_DOCS_OUTPUT}/html/index.html"
      VERBATIM)
  else()
    message(STATUS "granum: doxygen not found (Debian: doxygen): no docs target")
  endif()
  if(GRANUM_FUZZ)
    add_subdirectory(tests/fuzz)
  endif()
endif()
