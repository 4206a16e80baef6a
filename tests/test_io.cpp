// The packing format reads back exactly; malformed files are refused with the line and reason.
#include <doctest/doctest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include <granum/io/json.hpp>
#include <granum/io/packing_csv.hpp>
#include <granum/io/vtk.hpp>
#include "support.hpp"

using namespace granum;
namespace fs = std::filesystem;

namespace {
std::string scratch(const std::string& name) {
  const auto dir = fs::temp_directory_path() / "granum_tests";
  fs::create_directories(dir);
  return (dir / name).string();
}
std::string write_text(const std::string& name, const std::string& text) {
  const std::string path = scratch(name);
  std::ofstream(path) << text;
  return path;
}
}  // namespace

TEST_CASE_TEMPLATE("packing files read back exactly, in id order", T,
                   std::integral_constant<int, 2>, std::integral_constant<int, 3>) {
  constexpr int D = T::value;
  auto p = testing::lattice_packing<double, D>(4, 0.01, 0.02, 0.2, 0.1, 0.3, 77);
  boundary::periodic_box<D> box(testing::cube<D>(4 * 0.02 * 0.98));
  // shuffle the internal order the way a neighbour-list sort does
  std::vector<std::uint32_t> order(p.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = std::uint32_t(order.size() - 1 - i);
  p.permute(order);
  const std::string path = scratch("packing" + std::to_string(D) + ".csv");
  io::write_packing(path, p, box);
  const auto back = io::read_packing<double, D>(path, 20.0);
  REQUIRE(back.particles.size() == p.size());
  CHECK(back.box_lengths == box.lengths());
  for (std::size_t k = 0; k < p.size(); ++k) {
    const std::size_t i = p.size() - 1 - k;  // id k sits at internal index N−1−k
    CHECK(back.particles.ids()[k] == std::int64_t(k));
    CHECK(back.particles.positions()[k] == p.positions()[i]);
    CHECK(back.particles.radii()[k] == p.radii()[i]);
    CHECK(back.particles.velocities()[k] == p.velocities()[i]);
    CHECK(back.particles.masses()[k] == doctest::Approx(p.masses()[i]).epsilon(1e-15));
  }
}

TEST_CASE("malformed packing files are refused with the line number and the reason") {
  struct bad {
    const char* text;
    const char* reason;
  } cases[] = {
      {"", "empty"},
      {"box 1 1\nx,y,radius\n", "first line"},
      {"# box 1\nx,y,radius\n0.1,0.1,0.01\n", "fewer than 2 lengths"},
      {"# box 1 1 1\nx,y,radius\n0.1,0.1,0.01\n", "more than 2 lengths"},
      {"# box 1 1\nx,radius\n0.1,0.01\n", "no 'y' column"},
      {"# box 1 1\nx,y\n0.1,0.1\n", "no 'radius' column"},
      {"# box 1 1\nx,y,radius\n0.1,abc,0.01\n", ":3: 'abc' is not a number"},
      {"# box 1 1\nx,y,radius\n0.1,0.2,0.01\n0.1,nan,0.01\n", ":4: 'nan' is not finite"},
      {"# box 1 1\nx,y,radius\n0.1,0.2,-0.01\n", ":3: radius must be positive"},
      {"# box 1 1\nx,y,radius\n0.1,1.2,0.01\n", ":3: particle outside the box"},
      {"# box 1 1\nx,y,radius\n0.1,0.2\n", ":3: expected 3 fields, found 2"},
      {"# box 1 1\nid,x,y,radius\n1,0.1,0.2,0.01\n1,0.3,0.2,0.01\n", "ids are not unique"},
      {"# box 1 1\nx,y,radius\n", "no particles"},
  };
  int k = 0;
  for (const auto& c : cases) {
    const std::string path = write_text("bad" + std::to_string(k++) + ".csv", c.text);
    auto read = [&] { return io::read_packing<double, 2>(path, 20.0); };
    CHECK_THROWS_WITH_AS(read(), doctest::Contains(c.reason), invalid_input);
  }
  auto missing = [] { return io::read_packing<double, 2>(scratch("does_not_exist.csv"), 20.0); };
  CHECK_THROWS_WITH_AS(missing(), doctest::Contains("cannot open"), invalid_input);
}

TEST_CASE("VTK snapshots and the JSON summary are well formed") {
  auto p = testing::lattice_packing<float, 3>(3, 0.01, 0.0, 0.0, 0.0, 0.1, 1);
  boundary::periodic_box<3> box(testing::cube<3>(0.06));
  const std::string path = scratch("snapshot.vtu");
  io::write_vtu(path, p, box);
  std::ifstream in(path);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  CHECK(text.find("NumberOfPoints=\"27\"") != std::string::npos);
  CHECK(text.find("</VTKFile>") != std::string::npos);
  io::json j;
  j["a"] = 1.5;
  j["b"]["c"] = std::string("x\"y");
  j["nan"] = std::numeric_limits<double>::quiet_NaN();
  j["list"] = std::vector<std::string>{"p", "q"};
  CHECK(j.dump() == R"({"a":1.5,"b":{"c":"x\"y"},"nan":null,"list":["p","q"]})");
}
