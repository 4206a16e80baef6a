// Compile-only: every model satisfies its concept (a failure here is a build error).
#include <doctest/doctest.h>

#include <granum/concepts/system.hpp>
#include <granum/granum.hpp>

namespace granum_test_concepts {

namespace {
using namespace granum;

static_assert(Scalar<float> && Scalar<double> && !Scalar<int>);
static_assert(Dimension<2> && Dimension<3> && !Dimension<1>);

template <class S>
constexpr bool check_laws() {
  static_assert(ContactLaw<contact::linear_spring_dashpot<S>>);
  static_assert(ConservativeContactLaw<contact::linear_spring_dashpot<S>>);
  static_assert(HessianContactLaw<contact::linear_spring_dashpot<S>>);
  static_assert(StabilityBoundedLaw<contact::linear_spring_dashpot<S>>);
  static_assert(HistoryFreeContactLaw<contact::linear_spring_dashpot<S>>);
  static_assert(ContactLaw<contact::hertz<S>>);
  static_assert(HessianContactLaw<contact::hertz<S>>);
  static_assert(!StabilityBoundedLaw<contact::hertz<S>>);
  return true;
}
static_assert(check_laws<float>() && check_laws<double>());

template <int D>
constexpr bool check_boundaries() {
  static_assert(DeformationProtocol<boundary::fixed_shape<D>, D>);
  static_assert(DeformationProtocol<boundary::pure_shear<D, boundary::one_sided_cosine>, D>);
  static_assert(DeformationProtocol<boundary::pure_shear<D, boundary::symmetric_sine>, D>);
  static_assert(DeformationProtocol<boundary::pure_shear<D, boundary::linear_ramp>, D>);
  static_assert(DeformationProtocol<boundary::isotropic_strain<D>, D>);
  static_assert(Drive<boundary::affine_remap> && Drive<boundary::images_only>);
  return true;
}
static_assert(check_boundaries<2>() && check_boundaries<3>());

// A law without an energy is a ContactLaw but not a ConservativeContactLaw.
struct force_only_law {
  using scalar_type = double;
  using history_type = contact::no_history;
  static constexpr bool is_dissipative = false;
  double normal_force(const contact::normal_contact<double>& c) const { return c.overlap; }
  double elastic_force(const contact::normal_contact<double>& c) const { return c.overlap; }
};
static_assert(ContactLaw<force_only_law> && !ConservativeContactLaw<force_only_law>);

// Systems: the linear and Hertz laws give Hessian systems, a force-only law only a force system.
template <class Law>
using system_of = granum::particle_system<Law, boundary::periodic_box<2>, neighbor::verlet_list<2>,
                                          damping::background_friction<typename Law::scalar_type>>;
static_assert(HessianSystem<system_of<contact::linear_spring_dashpot<double>>>);
static_assert(HessianSystem<system_of<contact::hertz<float>>>);
static_assert(ForceSystem<system_of<force_only_law>> && !EnergySystem<system_of<force_only_law>>);
static_assert(Stepper<velocity_verlet, system_of<contact::linear_spring_dashpot<double>>>);
static_assert(DynamicsSystem<system_of<contact::hertz<float>>>);
static_assert(ForceSystem<granum::particle_system<contact::hertz<double>, boundary::periodic_box<3>,
                                                  neighbor::all_pairs>>);

// Frictionless particles carry no rotation: the storage is exactly translational.
template <class P>
concept has_rotation = requires(P p) {
  p.angular_velocities();
};
static_assert(!has_rotation<particles<double, 2>> && !has_rotation<particles<float, 3>>);
}  // namespace

// `using namespace granum` with the simulation type in scope: no collision with ::system.
TEST_CASE("particle_system is usable after using namespace granum") {
  using namespace granum;
  particle_system sys(contact::linear_spring_dashpot<double>(1e4),
                      boundary::periodic_box<2>({1.0, 1.0}), neighbor::all_pairs{});
  CHECK(sys.options().threads == 1);
}

}  // namespace granum_test_concepts
