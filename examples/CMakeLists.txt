# Example programs; binaries land in build/examples/.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/examples)

# The programs' flags (examples/common/cli.hpp) are parsed with CLI11 (Debian libcli11-dev).
find_package(CLI11 2 CONFIG QUIET)
if(CLI11_FOUND)
  add_library(granum_example_cli INTERFACE)
  target_link_libraries(granum_example_cli INTERFACE CLI11::CLI11)
  target_include_directories(granum_example_cli INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
else()
  message(STATUS "granum: CLI11 not found (Debian: libcli11-dev): only first_simulation is built "
                 "of the example programs")
endif()
if(GRANUM_WITH_ODEINT AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/model/CMakeLists.txt)
  add_subdirectory(model)
endif()

# Further targets, one fragment per component (minimisers, model, ...).
file(GLOB granum_fragments CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cmake)
foreach(fragment IN LISTS granum_fragments)
  include(${fragment})
endforeach()

if(GRANUM_WITH_JSON AND TARGET granum_example_cli)  # summary.json, moduli.json; flags
  add_executable(cyclic_pure_shear cyclic_pure_shear.cpp)
  target_link_libraries(cyclic_pure_shear PRIVATE granum::granum granum_example_cli granum_warnings)
  target_compile_definitions(cyclic_pure_shear PRIVATE GRANUM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  # Provenance for summary.json: the build type and every compile flag of the program (the
  # configuration's flags, then the options of the targets it links, OpenMP's among them).
  string(TOUPPER "${CMAKE_BUILD_TYPE}" granum_build_type)
  string(STRIP "${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_${granum_build_type}}" granum_config_flags)
  target_compile_definitions(cyclic_pure_shear PRIVATE
    GRANUM_BUILD_TYPE="${CMAKE_BUILD_TYPE}"
    GRANUM_BUILD_FLAGS="${granum_config_flags} $<JOIN:$<TARGET_PROPERTY:COMPILE_OPTIONS>, >")
else()
  message(STATUS "granum: cyclic_pure_shear needs nlohmann-json and CLI11; not built")
endif()

if(TARGET granum_example_cli)  # packing CSV <-> LAMMPS data file
  add_executable(convert_packing convert_packing.cpp)
  target_link_libraries(convert_packing PRIVATE granum::granum granum_example_cli granum_warnings)
endif()

add_executable(first_simulation first_simulation.cpp)
target_link_libraries(first_simulation PRIVATE granum::granum granum_warnings)
add_executable(settling_column settling_column.cpp)
target_link_libraries(settling_column PRIVATE granum::granum granum_warnings)
