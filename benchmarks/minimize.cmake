# One AQS step of 10 000 disks per minimiser (a driver printing a table; see benchmarks/lammps/).
add_executable(granum_aqs_step aqs_step.cpp)
target_link_libraries(granum_aqs_step PRIVATE granum::granum granum_warnings)
# CHOLMOD (Debian: libsuitesparse-dev), optional: granum_aqs_step then times its supernodal and
# simplicial factorisations of the same Hessian beside Eigen's.
find_path(GRANUM_CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse)
find_library(GRANUM_CHOLMOD_LIBRARY cholmod)
if(GRANUM_CHOLMOD_INCLUDE_DIR AND GRANUM_CHOLMOD_LIBRARY)
  target_include_directories(granum_aqs_step SYSTEM PRIVATE ${GRANUM_CHOLMOD_INCLUDE_DIR})
  target_link_libraries(granum_aqs_step PRIVATE ${GRANUM_CHOLMOD_LIBRARY})
  target_compile_definitions(granum_aqs_step PRIVATE GRANUM_HAVE_CHOLMOD=1)
else()
  message(STATUS "granum: CHOLMOD not found (Debian: libsuitesparse-dev): granum_aqs_step times "
                 "Eigen's sparse Cholesky only")
endif()
