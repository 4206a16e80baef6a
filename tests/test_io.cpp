// The packing format reads back exactly; malformed files are refused with the line and reason.
#include <doctest/doctest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include <granum/io/json.hpp>
#include <granum/io/packing_csv.hpp>
#include <granum/io/vtk.hpp>
#include "support.hpp"

namespace granum_test_io {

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

TEST_CASE("malformed packing files are refused with the file, the line and the reason") {
  struct bad {
    std::string text;
    const char* reason;
  } cases[] = {
      {"", "input: the file is empty"},
      {"\n", "input:1: the first line must be '# box Lx Ly'"},
      {"box 1 1\nx,y,radius\n", "input:1: the first line must be"},
      {"# box 1\nx,y,radius\n0.1,0.1,0.01\n", "input:1: the box line gives fewer than 2 lengths"},
      {"# box 1 1 1\nx,y,radius\n0.1,0.1,0.01\n", "input:1: the box line gives more than 2"},
      {"# box 1 0\nx,y,radius\n0.1,0.1,0.01\n", "input:1: box lengths must be positive, got '0'"},
      {"# box 1 -2\nx,y,radius\n", "input:1: box lengths must be positive"},
      {"# box 1 inf\nx,y,radius\n", "input:1: 'inf' is not finite"},
      {"# box 1 1e999\nx,y,radius\n", "input:1: '1e999' is out of the range of a double"},
      {"# box 1 1", "input: the header line is missing"},
      {"# box 1 1\nx,radius\n0.1,0.01\n", "input:2: the header has no 'y' column"},
      {"# box 1 1\nx,y\n0.1,0.1\n", "input:2: the header has no 'radius' column"},
      {"# box 1 1\nx,y,radius,x\n",
       "input:2: the header names the column 'x' twice (columns 1 and 4)"},
      {"# box 1 1\nx,y,,radius\n", "input:2: column 3 of the header has no name"},
      {"# box 1 1\nx,y,z,radius\n", "input:2: unknown column 'z'"},
      {"# box 1 1\nx,y,radius,mass\n", "input:2: unknown column 'mass'"},
      {"# box 1 1\n0.1,0.2,0.01\n", "input:2: unknown column '0.1'"},
      {"# box 1 1\nx,y,radius,vx\n0.1,0.2,0.01,0\n",
       "input:2: the header gives velocities but no 'vy'"},
      {"# box 1 1\nx,y,radius\n0.1,abc,0.01\n", "input:3: 'abc' is not a number"},
      {"# box 1 1\nx,y,radius\n0.1,,0.01\n", "input:3: '' is not a number"},
      {"# box 1 1\nx,y,radius\n0.1,0.2 0.3,0.01\n", "input:3: '0.2 0.3' is not a number"},
      {"# box 1 1\nx,y,radius\n0.1,0x1p-2,0.01\n", "input:3: '0x1p-2' is not a number"},
      {"# box 1 1\nx,y,radius\n0.1,0.2,0.01\n0.1,nan,0.01\n", "input:4: 'nan' is not finite"},
      {"# box 1 1\nx,y,radius\n0.1,-inf,0.01\n", "input:3: '-inf' is not finite"},
      {"# box 1 1\nx,y,radius\n0.1,1e309,0.01\n", "input:3: '1e309' is out of the range"},
      {"# box 1 1\nx,y,radius\n0.1,0.2,-0.01\n", "input:3: radius must be positive, got '-0.01'"},
      {"# box 1 1\nx,y,radius\n0.1,0.2,0\n", "input:3: radius must be positive"},
      {"# box 1 1\nx,y,radius\n0.1,0.2,0.25\n", "input:3: radius '0.25' is too large for the box"},
      {"# box 1 1\nx,y,radius\n0.1,1.2,0.01\n", "input:3: particle outside the box: y = '1.2'"},
      {"# box 1 1\nx,y,radius\n0.1,1,0.01\n",
       "input:3: particle outside the box: y = '1' is not in"},
      {"# box 1 1\nx,y,radius\n-0.1,0.5,0.01\n", "input:3: particle outside the box: x = '-0.1'"},
      {"# box 1 1\nx,y,radius\n0.1,0.2\n", "input:3: expected 3 fields, found 2"},
      {"# box 1 1\nx,y,radius\n0.1,0.2,0.01,\n", "input:3: expected 3 fields, found 4"},
      {"# box 1 1\nid,x,y,radius\n1,0.1,0.2,0.01\n\n1,0.3,0.2,0.01\n",
       "input:5: particle ids are not unique: id 1 is also on line 3"},
      {"# box 1 1\nx,y,radius\n0.5,0.5,0.01\n0.1,0.1,0.01\n0.5,0.5,0.02\n",
       "input:5: the particle is at the same position as the one on line 3"},
      {"# box 1 1\nid,x,y,radius\n-1,0.1,0.2,0.01\n", "input:3: id must be a non-negative integer"},
      {"# box 1 1\nid,x,y,radius\n1.5,0.1,0.2,0.01\n",
       "input:3: id must be a non-negative integer"},
      {"# box 1 1\nid,x,y,radius\n1e300,0.1,0.2,0.01\n", "input:3: id must be a non-negative"},
      {"# box 1 1\nid,x,y,radius\n99999999999999999999,0.1,0.2,0.01\n", "below 2^63"},
      {"# box 1 1\nx,y,radius\n", "input: the file lists no particles"},
      {"# box 1 1\nx,y,radius\n\n  \n\r\n", "input: the file lists no particles"},
      {"# box 1e9 1e9\nx,y,radius\n0.1,0.2,0.01\n", "input:1: the box holds 2.5e+21 cubes"},
      {std::string("# box 1 1\nx,y,radius\n0.1,\x01\xff,0.01\n"), "input:3: '\\x01\\xff' is not"},
      {std::string("\x7f"
                   "ELF\x02\x01\x01\0\0\0",
                   10),
       "input:1: the first line must be"},
      {"# box 1 1\nx,y,radius\n0.1,0.2,0.01" + std::string(5000, '0') + "\n",
       "input:3: line longer than 4096 bytes (packing_limits::max_line_length)"},
      {"# box 1 1 " + std::string(1 << 20, ' '), "input:1: line longer than 4096 bytes"},
  };
  for (const auto& c : cases) {
    CAPTURE(c.text.substr(0, 80));
    auto read = [&] { return io::read_packing_text<double, 2>(c.text, "input", 20.0); };
    CHECK_THROWS_WITH_AS(read(), doctest::Contains(c.reason), invalid_input);
  }
}

TEST_CASE("a message quotes at most 40 bytes of a bad field, escaped") {
  const std::string text = "# box 1 1\nx,y,radius\n0.1," + std::string(100, 'a') + ",0.01\n";
  auto read = [&] { return io::read_packing_text<double, 2>(text, "input", 20.0); };
  CHECK_THROWS_WITH_AS(read(),
                       ("input:3: '" + std::string(40, 'a') + "...' is not a number").c_str(),
                       invalid_input);
}

TEST_CASE("what a float cannot hold is refused in a float packing and read in a double one") {
  const std::string fast = "# box 1 1\nx,y,radius,vx,vy\n0.5,0.5,0.01,1e39,0\n";
  auto read_float = [&] { return io::read_packing_text<float, 2>(fast, "input", 20.0); };
  CHECK_THROWS_WITH_AS(read_float(),
                       doctest::Contains("input:3: velocity '1e39' does not fit in a float"),
                       invalid_input);
  CHECK(io::read_packing_text<double, 2>(fast, "input", 20.0).particles.velocities()[0][0] == 1e39);
  const std::string tiny = "# box 1e-40 1e-40\nx,y,radius\n0,0,1e-46\n";
  auto read_tiny = [&] { return io::read_packing_text<float, 2>(tiny, "input", 20.0); };
  CHECK_THROWS_WITH_AS(read_tiny(), doctest::Contains("input:3: radius '1e-46' or its mass"),
                       invalid_input);
  auto dense = [] {
    return io::read_packing_text<float, 2>("# box 1 1\nx,y,radius\n0.5,0.5,0.1\n", "input", 1e300);
  };
  CHECK_THROWS_WITH_AS(dense(), doctest::Contains("does not fit in a float"), invalid_input);
}

TEST_CASE("the reader's limits bound particles, line length and box cells, and can be raised") {
  const std::string three = "# box 1 1\nx,y,radius\n0.1,0.1,0.01\n0.2,0.1,0.01\n0.3,0.1,0.01\n";
  io::packing_limits limits;
  limits.max_particles = 2;
  auto read = [&] { return io::read_packing_text<double, 2>(three, "input", 20.0, limits); };
  CHECK_THROWS_WITH_AS(read(), "input:5: more than 2 particles (packing_limits::max_particles)",
                       invalid_input);
  limits.max_particles = 3;
  CHECK(read().particles.size() == 3);
  limits.max_line_length = 11;  // the particle lines have 12 bytes before the newline
  CHECK_THROWS_WITH_AS(read(), doctest::Contains("input:3: line longer than 11 bytes"),
                       invalid_input);
  limits.max_line_length = 12;
  CHECK(read().particles.size() == 3);
  // 50 x 50 cubes of the diameter 0.02
  limits.max_box_cells = 2499;
  CHECK_THROWS_WITH_AS(read(), doctest::Contains("input:1: the box holds 2500 cubes"),
                       invalid_input);
  limits.max_box_cells = 2500;
  CHECK(read().particles.size() == 3);
}

TEST_CASE(
    "the reader takes CRLF line ends, a byte-order mark, blank lines, '+' and any column order") {
  const std::string text =
      "\xEF\xBB\xBF# box 2 1\r\n radius , vy, y ,x,vx,id\r\n\r\n0.01,+1.5,0.25,1.75,-2,7\r\n"
      "0.02,0,0.5,0.5,0,3";
  const auto back = io::read_packing_text<double, 2>(text, "input", 20.0);
  REQUIRE(back.particles.size() == 2);
  CHECK(back.box_lengths == vec<double, 2>{2.0, 1.0});
  CHECK(back.particles.ids()[0] == 7);
  CHECK(back.particles.positions()[0] == vec<double, 2>{1.75, 0.25});
  CHECK(back.particles.velocities()[0] == vec<double, 2>{-2.0, 1.5});
  CHECK(back.particles.radii()[1] == 0.02);
  CHECK(back.particles.masses()[1] == doctest::Approx(20.0 * 3.141592653589793 * 0.02 * 0.02));
}

TEST_CASE("a missing file, a directory, an empty file and binary garbage are refused by name") {
  auto read = [](const std::string& path) { return io::read_packing<double, 2>(path, 20.0); };
  const std::string missing = scratch("does_not_exist.csv");
  CHECK_THROWS_WITH_AS(
      read(missing),
      ("cannot open packing file '" + missing + "': No such file or directory").c_str(),
      invalid_input);
  const std::string directory = scratch("a_directory.csv");
  fs::create_directories(directory);
  CHECK_THROWS_WITH_AS(read(directory),
                       ("'" + directory + "' is a directory, not a packing file").c_str(),
                       invalid_input);
  const std::string empty = write_text("empty.csv", "");
  CHECK_THROWS_WITH_AS(read(empty), (empty + ": the file is empty").c_str(), invalid_input);
  std::string garbage(1 << 16, '\0');
  std::mt19937 rng(12);
  MESSAGE("garbage seed 12");
  for (auto& byte : garbage) byte = char(rng());
  const std::string binary = write_text("garbage.csv", garbage);
  const std::string first_line = binary + ":1: ";
  CHECK_THROWS_WITH_AS(read(binary), doctest::Contains(first_line.c_str()), invalid_input);
  const std::string huge_line =
      write_text("huge_line.csv", "# box 1 1\n" + std::string(1 << 22, '1'));
  CHECK_THROWS_WITH_AS(
      read(huge_line),
      (huge_line + ":2: line longer than 4096 bytes (packing_limits::max_line_length)").c_str(),
      invalid_input);
}

TEST_CASE("a float packing reads back bit for bit through a stream") {
  auto p = testing::lattice_packing<float, 3>(3, 0.01, 0.02, 0.2, 0.1, 0.3, 5);
  boundary::periodic_box<3> box(testing::cube<3>(3 * 0.02 * 0.98));
  std::ostringstream out;
  io::write_packing(out, p, box);
  const auto back = io::read_packing_text<float, 3>(out.str(), "stream", 20.0);
  REQUIRE(back.particles.size() == p.size());
  CHECK(back.box_lengths == box.lengths());
  for (std::size_t i = 0; i < p.size(); ++i) {
    CHECK(back.particles.positions()[i] == box.wrap(p.positions()[i]));
    CHECK(back.particles.radii()[i] == p.radii()[i]);
    CHECK(back.particles.velocities()[i] == p.velocities()[i]);
    CHECK(back.particles.masses()[i] == p.masses()[i]);
  }
  std::ostringstream again;
  io::write_packing(again, back.particles, box);
  CHECK(again.str() == out.str());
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

}  // namespace granum_test_io
