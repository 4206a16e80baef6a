// LAMMPS data files (atom_style sphere): granum's files read back exactly, files that LAMMPS
// wrote (tests/data/lammps, made by the .in scripts beside them with LAMMPS 29 Sep 2021) read
// with the masses LAMMPS assigned, and malformed files are refused with file, line and problem.
#include <doctest/doctest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <string>

#include <granum/io/lammps_data.hpp>
#include <granum/io/packing.hpp>
#include "support.hpp"

namespace granum_test_lammps_data {

using namespace granum;
namespace fs = std::filesystem;

namespace {

std::string scratch_file(const std::string& name) {
  const auto dir = fs::temp_directory_path() / "granum_tests";
  fs::create_directories(dir);
  return (dir / name).string();
}

std::string fixture(const std::string& name) {
  return std::string(GRANUM_TEST_DATA_DIR) + "/lammps/" + name;
}

/// A valid 2D file with `atoms_line`, `atom_row` (of atom 2) and `tail` substituted.
std::string small_file(const std::string& atoms_line = "2 atoms",
                       const std::string& atom_row = "2 1 0.01 100 0.5 0.5 0",
                       const std::string& tail = "") {
  return "title\n\n" + atoms_line +
         "\n1 atom types\n\n0 1 xlo xhi\n0 1 ylo yhi\n-0.1 0.1 zlo zhi\n\nAtoms # sphere\n\n"
         "1 1 0.01 100 0.25 0.25 0\n" +
         atom_row + "\n" + tail;
}

std::string write_text(const std::string& name, const std::string& text) {
  const std::string path = scratch_file(name);
  std::ofstream(path) << text;
  return path;
}

}  // namespace

TEST_CASE_TEMPLATE("LAMMPS data files written by granum read back exactly", T,
                   std::integral_constant<int, 2>, std::integral_constant<int, 3>) {
  constexpr int D = T::value;
  auto p = testing::lattice_packing<double, D>(4, 0.01, 0.05, 0.3, 0.2, 0.1, 11);
  // ids that are not 0..N−1 and not in storage order
  particles<double, D> q;
  for (std::size_t i = 0; i < p.size(); ++i)
    q.add(p.positions()[i], p.radii()[i], p.masses()[i], p.velocities()[i],
          std::int64_t(3 * (p.size() - i)));
  const boundary::periodic_box<D> box(testing::cube<D>(4 * 0.02 * 0.95));
  const std::string path = scratch_file("round_trip_" + std::to_string(D) + "d.data");
  io::write_lammps_data(path, q, box);
  CHECK(io::detect_packing_format(path) == io::packing_format::lammps_data);
  const auto back = io::read_lammps_data<double, D>(path);
  REQUIRE(back.particles.size() == q.size());
  CHECK(back.has_velocities);
  CHECK(back.origin == vec<double, D>::Zero());
  CHECK(back.box_lengths == box.lengths());
  for (std::size_t k = 0; k < q.size(); ++k) {
    const std::size_t i = q.size() - 1 - k;  // the file is in id order
    CAPTURE(k);
    CHECK(back.particles.ids()[k] == q.ids()[i]);
    CHECK(back.particles.positions()[k] == box.wrap(q.positions()[i]));
    CHECK(back.particles.radii()[k] == q.radii()[i]);
    CHECK(back.particles.velocities()[k] == q.velocities()[i]);
    // the mass goes through ρ = m / ((4/3) π r³) and back: equal to rounding
    CHECK(back.particles.masses()[k] == doctest::Approx(q.masses()[i]).epsilon(1e-14));
  }
  // Given a density, masses follow from it as in the packing CSV: ρ π r² (2D), ρ (4/3) π r³.
  const auto by_density = io::read_lammps_data<float, D>(path, 20.0);
  const double r = double(by_density.particles.radii()[0]);
  const double expected =
      D == 2 ? 20 * std::numbers::pi * r * r : 20 * 4.0 / 3 * std::numbers::pi * r * r * r;
  CHECK(double(by_density.particles.masses()[0]) == doctest::Approx(expected).epsilon(1e-6));
}

TEST_CASE("a 2D file LAMMPS wrote reads with the disk masses LAMMPS set (density/disc)") {
  const std::string path = fixture("fixture_2d.data");
  CHECK(io::detect_packing_format(path) == io::packing_format::lammps_data);
  const auto d = io::read_lammps_data<double, 2>(path);
  REQUIRE(d.particles.size() == 4);
  CHECK(d.box_lengths[0] == doctest::Approx(0.1));
  CHECK(d.box_lengths[1] == doctest::Approx(0.08));
  // fixture_2d.in: atoms at (0.01, 0.02), (0.05, 0.03), (0.08, 0.07), (0.0999, 0.0001) with
  // diameters 0.008, 0.012, 0.0148, 0.0074 and "set group all density/disc 20": m = 20 π r².
  const double x[] = {0.01, 0.05, 0.08, 0.0999}, y[] = {0.02, 0.03, 0.07, 0.0001};
  const double diameter[] = {0.008, 0.012, 0.0148, 0.0074};
  for (std::size_t i = 0; i < 4; ++i) {
    CAPTURE(i);
    CHECK(d.particles.ids()[i] == std::int64_t(i));  // LAMMPS id i + 1
    CHECK(d.particles.positions()[i][0] == doctest::Approx(x[i]).epsilon(1e-15));
    CHECK(d.particles.positions()[i][1] == doctest::Approx(y[i]).epsilon(1e-15));
    const double r = diameter[i] / 2;
    CHECK(d.particles.radii()[i] == doctest::Approx(r).epsilon(1e-15));
    CHECK(d.particles.masses()[i] == doctest::Approx(20 * std::numbers::pi * r * r).epsilon(1e-14));
  }
  // "velocity all set 0.1 -0.2 0", then atom 3 set to (-0.3, 0.05)
  CHECK(d.has_velocities);
  CHECK(d.particles.velocities()[0] == vec<double, 2>{0.1, -0.2});
  CHECK(d.particles.velocities()[2] == vec<double, 2>{-0.3, 0.05});
}

TEST_CASE("a 3D file LAMMPS wrote, with a box that does not start at the origin") {
  const auto d = io::read_lammps_data<double, 3>(fixture("fixture_3d.data"));
  REQUIRE(d.particles.size() == 3);
  CHECK(d.origin == vec<double, 3>{-0.05, 0.0, 0.01});
  CHECK(d.box_lengths[0] == doctest::Approx(0.1));
  CHECK(d.box_lengths[2] == doctest::Approx(0.06));
  // atom 1 at (−0.04, 0.02, 0.02): relative to the origin (0.01, 0.02, 0.01)
  CHECK(d.particles.positions()[0][0] == doctest::Approx(0.01));
  CHECK(d.particles.positions()[0][2] == doctest::Approx(0.01));
  // "set group all density 2500": m = 2500 (4/3) π r³
  const double r = 0.007;
  CHECK(d.particles.masses()[1] ==
        doctest::Approx(2500 * 4.0 / 3 * std::numbers::pi * r * r * r).epsilon(1e-14));
  CHECK(d.particles.velocities()[2] == vec<double, 3>{0.01, 0.02, -0.03});
  // the 3D file read as 2D: z is not 0, and zlo > 0
  CHECK_THROWS_WITH_AS((io::read_lammps_data<double, 2>(fixture("fixture_3d.data"))),
                       doctest::Contains("a 2D file needs zlo < 0 < zhi"), invalid_input);
}

TEST_CASE("malformed LAMMPS data files are refused with the file, the line and the problem") {
  const auto refused = [](const std::string& text, const std::string& needle) {
    const std::string path = write_text("malformed.data", text);
    CAPTURE(text);
    CHECK_THROWS_WITH_AS((io::read_lammps_data<double, 2>(path)), doctest::Contains(needle.c_str()),
                         invalid_input);
  };
  refused(small_file("3 atoms"),
          "malformed.data: the Atoms section has 2 rows; the header gives 3");
  refused(small_file("2 atoms", "2 1 0.01 100 0.5 abc 0"), "malformed.data:13: the position 'abc'");
  refused(small_file("2 atoms", "2 1 0.01 100 0.5 0.5"), "malformed.data:13: an Atoms row");
  refused(small_file("2 atoms", "2 1 0.01 100 1.5 0.5 0"),
          "malformed.data:13: atom 2 outside the box: x = 1.5");
  refused(small_file("2 atoms", "2 1 0.01 100 0.5 0.5 0.2"), "malformed.data:13: z = 0.2 in a 2D");
  refused(small_file("2 atoms", "1 1 0.01 100 0.5 0.5 0"), "malformed.data:13: atom id 1 repeated");
  refused(small_file("2 atoms", "2 1 -0.01 100 0.5 0.5 0"),
          "malformed.data:13: the diameter must be positive");
  refused(small_file("2 atoms", "2 1 0.01 nan 0.5 0.5 0"), "the density 'nan' is not a finite");
  refused(small_file("2 atoms\n0 0 0 xy xz yz"), "malformed.data:4: a triclinic box");
  refused(small_file("2 atoms\n3 bonds"), "malformed.data:4: unsupported header line '3 bonds'");
  refused(small_file("2 atoms", "2 1 0.01 100 0.5 0.5 0", "\nMasses\n\n1 1.0\n"),
          "malformed.data:15: unsupported section 'Masses'");
  refused(small_file("2 atoms", "2 1 0.01 100 0.5 0.5 0",
                     "\nVelocities\n\n1 0 0 0 0 0 0\n7 0 0 0 0 0 0\n"),
          "malformed.data:18: velocity of atom 7");
  std::string atomic = small_file();
  atomic.replace(atomic.find("# sphere"), 8, "# atomic");
  refused(atomic, "malformed.data:10: atom style 'atomic'");
  refused("title\n\n2 atoms\n1 atom types\n\n0 1 xlo xhi\n0 1 ylo yhi\n-0.1 0.1 zlo zhi\n",
          "has no Atoms section");
  refused(small_file("1 atom types"), "no 'N atoms' line");
  CHECK_THROWS_WITH_AS((io::read_lammps_data<double, 2>(scratch_file("absent.data"))),
                       doctest::Contains("cannot open"), invalid_input);
  // neither format
  const std::string other = write_text("other.txt", "hello\nworld\n");
  CHECK_THROWS_WITH_AS(io::detect_packing_format(other), doctest::Contains("neither a packing CSV"),
                       invalid_input);
  // a packing CSV is recognised as one
  const std::string csv = write_text("packing.csv", "# box 1 1\nx,y,radius\n0.5,0.5,0.01\n");
  CHECK(io::detect_packing_format(csv) == io::packing_format::csv);
}

TEST_CASE("read_any_packing reads either format by its content") {
  const std::string csv = write_text("any.csv", "# box 1 1\nx,y,radius\n0.5,0.5,0.01\n");
  const auto from_csv = io::read_any_packing<double, 2>(csv, 20.0);
  CHECK(from_csv.particles.masses()[0] == doctest::Approx(20 * std::numbers::pi * 1e-4));
  CHECK_THROWS_WITH_AS((io::read_any_packing<double, 2>(csv, std::nullopt)),
                       doctest::Contains("has no masses"), invalid_input);
  const auto from_lammps =
      io::read_any_packing<double, 2>(fixture("fixture_2d.data"), std::nullopt);
  CHECK(from_lammps.particles.size() == 4);
  CHECK(from_lammps.box_lengths[1] == doctest::Approx(0.08));
}

}  // namespace granum_test_lammps_data
