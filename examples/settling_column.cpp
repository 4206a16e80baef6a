// A frictional column: spheres of glass-like density dropped from a loose lattice onto a flat
// wall under gravity, in a box periodic across the column, until they come to rest. Prints the
// packing fraction of the column's middle and the force on the wall, which at rest carries the
// whole weight; writes a VTK series (velocity, angular velocity) for ParaView.
//
//   settling_column [PARTICLES [OUTPUT_DIRECTORY]]     (defaults: 1000, settling_column/)
//
// Exits 1 if the column does not come to rest within the time allowed, or if the wall's force
// differs from the weight by more than 1 %.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include <granum/granum.hpp>
#include <granum/io/vtk.hpp>

int main(int argc, char** argv) {
  using namespace granum;
  constexpr int D = 3;
  const int count = argc > 1 ? std::atoi(argv[1]) : 1000;
  const std::filesystem::path out_dir = argc > 2 ? argv[2] : "settling_column";
  if (count < 10) {
    std::fprintf(stderr, "settling_column: PARTICLES must be at least 10, got '%s'\n", argv[1]);
    return 2;
  }
  std::filesystem::create_directories(out_dir);

  // spheres of radius 1 mm ± 10 %, density 2500 kg/m³; contacts: e ≈ 0.5, μ = 0.5
  const double r0 = 1e-3, density = 2500, kn = 1e3, g = 9.81, mu = 0.5;
  const double m0 = density * ball_volume<D>(r0);
  const double mstar = 0.5 * m0;
  const double gamma_n = 2 * 0.2 * std::sqrt(kn * mstar);  // ζ = 0.2
  const contact::linear_spring_dashpot<double> normal(kn, gamma_n);
  const contact::linear_coulomb_friction<double> friction(2.0 / 7.0 * kn, gamma_n, mu);

  // a loose lattice of 5 × 5 columns (4 r0 apart) above the wall at y = 2 r0
  const int across = 5;
  const double spacing = 4 * r0, width = across * spacing, wall = 2 * r0;
  const int layers = (count + across * across - 1) / (across * across);
  const double height = wall + (layers + 2) * spacing + 10 * r0;
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  rotating_particles<double, D> p;
  for (int k = 0; k < count; ++k) {
    const int ix = k % across, iz = (k / across) % across, iy = k / (across * across);
    const vec<double, D> x((ix + 0.5) * spacing + 0.5 * r0 * u(rng),
                           wall + (iy + 1) * spacing + 0.5 * r0 * u(rng),
                           (iz + 0.5) * spacing + 0.5 * r0 * u(rng));
    p.add_with_density(x, r0 * (1 + 0.1 * u(rng)), density);
  }
  double weight = 0;
  for (double m : p.masses()) weight += m * g;

  using box = boundary::periodic_box<D>;
  frictional_system sys(normal, friction, box(boundary::fixed_shape<D>{{width, height, width}}),
                        neighbor::verlet_list<D>{}, damping::no_background_friction{},
                        boundary::gravity<D>({0, -g, 0}),
                        {boundary::flat_wall<D>({0, 1, 0}, wall)});
  const double dt = contact::collision_time(kn, gamma_n, mstar) / 50;

  // observe every 2 ms: a VTK snapshot, and rest once the fastest particle is below 1 mm/s
  std::vector<std::pair<std::string, double>> snapshots;
  const std::size_t every_steps = std::size_t(std::llround(2e-3 / dt));
  auto watch = [&](const auto& s, const auto& q, const step_info& info) {
    double fastest = 0;
    for (const auto& v : q.velocities()) fastest = std::max(fastest, v.norm());
    const std::string name = "column_" + std::to_string(snapshots.size()) + ".vtu";
    io::write_vtu((out_dir / name).string(), q, s.boundary());
    snapshots.emplace_back(name, info.time);
    if (snapshots.size() % 25 == 1)
      std::printf("t = %.3f s  fastest %.2e m/s  force on the wall %.4e N (weight %.4e N)\n",
                  info.time, fastest, -s.wall_forces()[0][1], weight);
    return info.time > 0.05 && fastest < 1e-3 ? observer_action::stop : observer_action::proceed;
  };
  const std::size_t most = std::size_t(std::llround(2.0 / dt));  // 2 s at most
  const run_result r = integrate_steps(velocity_verlet{}, sys, p, dt, most, every(every_steps, watch));
  io::write_pvd((out_dir / "column.pvd").string(), snapshots);
  if (r.status != run_status::stopped) {
    std::fprintf(stderr, "settling_column: %s after %zu steps (%.3f s): the column did not come "
                         "to rest\n", to_string(r.status), r.steps, r.time);
    return 1;
  }

  // packing fraction of the middle of the column: the volume of the spheres whose centres lie
  // between 3 r0 above the wall and 3 r0 below the top, over that slab (at least 2 r0 thick)
  double top = 0;
  for (std::size_t i = 0; i < p.size(); ++i) top = std::max(top, p.positions()[i][1] + p.radii()[i]);
  const double low = wall + 3 * r0, high = top - 3 * r0;
  double solid = 0;
  for (std::size_t i = 0; i < p.size(); ++i)
    if (p.positions()[i][1] > low && p.positions()[i][1] < high) solid += ball_volume<D>(p.radii()[i]);
  const bool measurable = high - low >= 2 * r0;
  const double fraction = measurable ? solid / (width * width * (high - low)) : 0.0;
  const vec<double, D> on_wall = sys.wall_forces()[0];
  const double mismatch = std::abs(-on_wall[1] - weight) / weight;
  std::printf("at rest after %.3f s (%zu steps of %.3g s): column height %.2f mm\n", r.time,
              r.steps, dt, 1e3 * (top - wall));
  if (measurable) {
    std::printf("packing fraction %.3f in the middle of the column\n", fraction);
  } else {
    std::printf("packing fraction: the column is too short for a slab away from its ends\n");
  }
  std::printf("force on the wall (%.4e, %.4e, %.4e) N; weight %.4e N; |F_y + W|/W = %.2e\n",
              on_wall[0], on_wall[1], on_wall[2], weight, mismatch);
  std::printf("VTK series: %s\n", (out_dir / "column.pvd").string().c_str());
  return mismatch < 0.01 ? 0 : 1;
}
