// Must not compile: a system without prepare(p) handed to integrate_steps. The build fails with
// the driver's message naming what is missing (tests/compile_fail.cmake checks it).
#include <granum/granum.hpp>

struct system_without_prepare {
  using particles_type = granum::particles<double, 2>;
  using law_type = granum::contact::linear_spring_dashpot<double>;
  static constexpr int dimension = 2;
  law_type law_{1e4, 0.1};
  granum::boundary::periodic_box<2> box_{granum::vec<double, 2>(1.0, 1.0)};
  granum::neighbor::all_pairs search_;
  const law_type& law() const { return law_; }
  const granum::boundary::periodic_box<2>& boundary() const { return box_; }
  const granum::neighbor::all_pairs& search() const { return search_; }
  void compute_forces(particles_type&) {}
  void advance_to(double, particles_type&) {}
};
static_assert(granum::ForceSystem<system_without_prepare>);

int main() {
  system_without_prepare sys;
  granum::particles<double, 2> p;
  p.add({0.5, 0.5}, 0.1, 1.0);
  return int(granum::integrate_steps(granum::velocity_verlet{}, sys, p, 1e-4, 10).steps);
}
