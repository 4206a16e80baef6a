find_package(benchmark REQUIRED)

# Further targets, one fragment per component (minimisers, model, ...).
file(GLOB granum_fragments CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cmake)
foreach(fragment IN LISTS granum_fragments)
  include(${fragment})
endforeach()
