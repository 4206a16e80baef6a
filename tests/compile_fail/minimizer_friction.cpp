// Must not compile: a Newton minimiser on a frictional system, whose tangential forces follow a
// history rather than an energy of the positions (only FIRE applies). The build fails with
// minimize()'s message.
#include <granum/granum.hpp>
#include <granum/minimize/minimize.hpp>

int main() {
  granum::frictional_system sys(granum::contact::linear_spring_dashpot<double>(1e4, 0.0),
                                granum::contact::linear_coulomb_friction<double>(3e3, 0.0, 0.5),
                                granum::boundary::periodic_box<2>({1.0, 1.0}),
                                granum::neighbor::verlet_list<2>{});
  granum::rotating_particles<double, 2> p;
  p.add({0.5, 0.5}, 0.1, 1.0);
  return int(granum::minimize::minimize(sys, p, granum::minimize::trust_region{}).iterations);
}
