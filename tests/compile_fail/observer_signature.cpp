// Must not compile: an observer that does not take (system, particles, step_info). The build
// fails with the drivers' message on the observer signature (tests/compile_fail.cmake checks it).
#include <granum/granum.hpp>

int main() {
  granum::particle_system sys(granum::contact::linear_spring_dashpot<double>{1e4, 0.1},
                              granum::boundary::periodic_box<2>({1.0, 1.0}),
                              granum::neighbor::verlet_list<2>{});
  granum::particles<double, 2> p;
  p.add({0.5, 0.5}, 0.1, 1.0);
  auto observer = [](const auto&, const auto&, std::size_t step) { return step; };
  return int(granum::integrate_steps(granum::velocity_verlet{}, sys, p, 1e-4, 10, observer).steps);
}
