// Must not compile: a minimiser that needs Hessian-vector products on a system whose law has no
// stiffness. The build fails with minimize()'s message (tests/compile_fail.cmake checks it).
#include <granum/granum.hpp>
#include <granum/minimize/minimize.hpp>

struct force_only_law {
  using scalar_type = double;
  using history_type = granum::contact::no_history;
  static constexpr bool is_dissipative = false;
  double normal_force(const granum::contact::normal_contact<double>& c) const { return c.overlap; }
  double elastic_force(const granum::contact::normal_contact<double>& c) const { return c.overlap; }
};

int main() {
  granum::particle_system sys(force_only_law{}, granum::boundary::periodic_box<2>({1.0, 1.0}),
                              granum::neighbor::verlet_list<2>{});
  granum::particles<double, 2> p;
  p.add({0.5, 0.5}, 0.1, 1.0);
  return int(granum::minimize::minimize(sys, p, granum::minimize::trust_region{}).iterations);
}
