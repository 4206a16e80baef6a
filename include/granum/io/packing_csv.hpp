#pragma once
// The packing format (CSV):
//   # box Lx Ly            (3D: # box Lx Ly Lz; the box spans [0, L) from the origin)
//   id,x,y,radius,vx,vy    (header: x, y[, z], radius required; id and vx, vy[, vz] optional)
//   0,0.1,0.2,0.005,0,0    (one particle per line)
// Particles are written in id order whatever order the library keeps them in. Malformed files
// (missing column, non-numeric or non-finite value, non-positive radius, particle outside the
// box) are refused with the line number and the reason.

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <numeric>
#include <sstream>
#include <string>
#include <vector>

#include "granum/core/error.hpp"
#include "granum/core/particles.hpp"

namespace granum::io {

template <Scalar S, int D>
struct packing_file {
  granum::particles<S, D> particles;
  vec<double, D> box_lengths;
};

namespace detail {

inline std::vector<std::string> split(const std::string& line, char sep) {
  std::vector<std::string> out;
  std::string item;
  std::istringstream in(line);
  while (std::getline(in, item, sep)) {
    const auto b = item.find_first_not_of(" \t\r");
    const auto e = item.find_last_not_of(" \t\r");
    out.push_back(b == std::string::npos ? std::string() : item.substr(b, e - b + 1));
  }
  if (!line.empty() && line.back() == sep) out.emplace_back();
  return out;
}

inline double parse_number(const std::string& text, const std::string& where) {
  double value = 0;
  const char* first = text.data();
  const char* last = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(first, last, value);
  if (text.empty() || ec != std::errc() || ptr != last) {
    throw invalid_input(where + ": '" + text + "' is not a number");
  }
  if (!std::isfinite(value)) throw invalid_input(where + ": '" + text + "' is not finite");
  return value;
}

/// 17 significant digits: reads back to the same double.
inline std::string exact(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.17g", value);
  return buffer;
}

}  // namespace detail

/// Reads a packing; masses follow from the density (ρπr² in 2D, ρ(4/3)πr³ in 3D).
template <Scalar S, int D>
packing_file<S, D> read_packing(const std::string& path, double density) {
  require_positive("density", density);
  std::ifstream in(path);
  if (!in) throw invalid_input("cannot open packing file '" + path + "'");
  auto where = [&](std::size_t line) { return path + ":" + std::to_string(line); };
  std::string line;
  std::size_t number = 0;
  packing_file<S, D> out;
  // box line
  if (!std::getline(in, line)) throw invalid_input(path + ": the file is empty");
  ++number;
  {
    std::istringstream box(line);
    std::string hash, word;
    box >> hash >> word;
    if (hash != "#" || word != "box") {
      throw invalid_input(where(number) + ": the first line must be '# box Lx Ly" +
                          std::string(D == 3 ? " Lz'" : "'") + ", got '" + line + "'");
    }
    for (int a = 0; a < D; ++a) {
      std::string value;
      if (!(box >> value)) {
        throw invalid_input(where(number) + ": the box line gives fewer than " + std::to_string(D) +
                            " lengths (is this a " + std::to_string(D) + "D packing?)");
      }
      out.box_lengths[a] = detail::parse_number(value, where(number));
      if (!(out.box_lengths[a] > 0))
        throw invalid_input(where(number) + ": box lengths must be positive");
    }
    std::string extra;
    if (box >> extra) {
      throw invalid_input(where(number) + ": the box line gives more than " + std::to_string(D) +
                          " lengths (is this a " + std::to_string(5 - D) + "D packing?)");
    }
  }
  // header
  if (!std::getline(in, line)) throw invalid_input(path + ": the header line is missing");
  ++number;
  const auto header = detail::split(line, ',');
  auto column = [&](const std::string& name) -> int {
    const auto it = std::find(header.begin(), header.end(), name);
    return it == header.end() ? -1 : int(it - header.begin());
  };
  const char* axes[] = {"x", "y", "z"};
  const char* velocity_names[] = {"vx", "vy", "vz"};
  int position_columns[3], velocity_columns[3];
  bool has_velocity = true;
  for (int a = 0; a < D; ++a) {
    position_columns[a] = column(axes[a]);
    if (position_columns[a] < 0) {
      throw invalid_input(where(number) + ": the header has no '" + axes[a] + "' column");
    }
    velocity_columns[a] = column(velocity_names[a]);
    has_velocity = has_velocity && velocity_columns[a] >= 0;
  }
  const int radius_column = column("radius");
  if (radius_column < 0) throw invalid_input(where(number) + ": the header has no 'radius' column");
  const int id_column = column("id");

  std::vector<std::int64_t> seen_ids;
  while (std::getline(in, line)) {
    ++number;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const auto fields = detail::split(line, ',');
    if (fields.size() != header.size()) {
      throw invalid_input(where(number) + ": expected " + std::to_string(header.size()) +
                          " fields, found " + std::to_string(fields.size()));
    }
    vec<double, D> x;
    vec<S, D> v = vec<S, D>::Zero();
    for (int a = 0; a < D; ++a) {
      x[a] = detail::parse_number(fields[std::size_t(position_columns[a])], where(number));
      if (!(x[a] >= 0 && x[a] < out.box_lengths[a])) {
        throw invalid_input(where(number) + ": particle outside the box: " + axes[a] + " = " +
                            fields[std::size_t(position_columns[a])] + " is not in [0, " +
                            detail::exact(out.box_lengths[a]) + ")");
      }
      if (has_velocity)
        v[a] = S(detail::parse_number(fields[std::size_t(velocity_columns[a])], where(number)));
    }
    const double radius = detail::parse_number(fields[std::size_t(radius_column)], where(number));
    if (!(radius > 0)) {
      throw invalid_input(where(number) + ": radius must be positive, got " +
                          fields[std::size_t(radius_column)]);
    }
    std::int64_t id = std::int64_t(out.particles.size());
    if (id_column >= 0) {
      const double value = detail::parse_number(fields[std::size_t(id_column)], where(number));
      if (value < 0 || value != std::floor(value)) {
        throw invalid_input(where(number) + ": id must be a non-negative integer, got " +
                            fields[std::size_t(id_column)]);
      }
      id = std::int64_t(value);
    }
    seen_ids.push_back(id);
    out.particles.add_with_density(x, S(radius), S(density), v, id);
  }
  if (out.particles.empty()) throw invalid_input(path + ": the file lists no particles");
  std::sort(seen_ids.begin(), seen_ids.end());
  if (std::adjacent_find(seen_ids.begin(), seen_ids.end()) != seen_ids.end()) {
    throw invalid_input(path + ": particle ids are not unique");
  }
  return out;
}

/// Writes a packing in id order (positions wrapped into [0, L)), atomically: a temporary file is
/// renamed into place, so a failed write leaves no partial file.
template <class Particles, class Box>
void write_packing(const std::string& path, const Particles& p, const Box& box) {
  constexpr int D = Particles::dimension;
  std::vector<std::size_t> order(p.size());
  std::iota(order.begin(), order.end(), std::size_t(0));
  std::sort(order.begin(), order.end(), [&](auto a, auto b) { return p.ids()[a] < p.ids()[b]; });
  const std::string temporary = path + ".part";
  {
    std::ofstream out(temporary);
    if (!out) throw run_error("cannot write '" + temporary + "'");
    out << "# box";
    for (int a = 0; a < D; ++a) out << ' ' << detail::exact(box.lengths()[a]);
    out << "\nid,x,y" << (D == 3 ? ",z" : "") << ",radius,vx,vy" << (D == 3 ? ",vz" : "") << '\n';
    for (std::size_t i : order) {
      const auto x = box.wrap(p.positions()[i]);
      out << p.ids()[i];
      for (int a = 0; a < D; ++a) out << ',' << detail::exact(x[a]);
      out << ',' << detail::exact(double(p.radii()[i]));
      for (int a = 0; a < D; ++a) out << ',' << detail::exact(double(p.velocities()[i][a]));
      out << '\n';
    }
    if (!out) throw run_error("writing '" + temporary + "' failed");
  }
  if (std::rename(temporary.c_str(), path.c_str()) != 0)
    throw run_error("cannot rename '" + temporary + "' to '" + path + "'");
}

}  // namespace granum::io
