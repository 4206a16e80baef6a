# One AQS step of 10 000 disks per minimiser (a driver printing a table; see benchmarks/lammps/).
add_executable(granum_aqs_step aqs_step.cpp)
target_link_libraries(granum_aqs_step PRIVATE granum::granum granum_warnings)
