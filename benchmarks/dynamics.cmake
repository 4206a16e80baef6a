# The dynamics of the seed scene: granum's force loop against a plain loop, and a full step.
add_executable(granum_dynamics_benchmark dynamics.cpp)
target_link_libraries(granum_dynamics_benchmark PRIVATE granum::granum benchmark::benchmark)
