#pragma once
// VTK output for ParaView: one unstructured-grid file (.vtu, ASCII) per snapshot with the
// particles as vertices (radius, velocity, force, id as point data; the angular velocity of
// particles that turn), and a .pvd collection that
// lists the snapshots with their times.

#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include "granum/core/error.hpp"
#include "granum/io/packing_csv.hpp"

namespace granum::io {

template <class Particles, class Box>
void write_vtu(const std::string& path, const Particles& p, const Box& box) {
  constexpr int D = Particles::dimension;
  std::ofstream out(path);
  if (!out) throw run_error("cannot write '" + path + "'");
  const std::size_t n = p.size();
  auto vector3 = [&](auto get) {
    for (std::size_t i = 0; i < n; ++i) {
      const auto v = get(i);
      for (int a = 0; a < 3; ++a)
        out << (a < D ? detail::exact(double(v[a])) : std::string("0")) << (a < 2 ? " " : "\n");
    }
  };
  out << "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"0.1\" "
         "byte_order=\"LittleEndian\">\n"
      << "<UnstructuredGrid>\n<Piece NumberOfPoints=\"" << n << "\" NumberOfCells=\"" << n
      << "\">\n"
      << "<PointData Scalars=\"radius\">\n<DataArray type=\"Float64\" Name=\"radius\" "
         "format=\"ascii\">\n";
  for (std::size_t i = 0; i < n; ++i) out << detail::exact(double(p.radii()[i])) << '\n';
  out << "</DataArray>\n<DataArray type=\"Int64\" Name=\"id\" format=\"ascii\">\n";
  for (std::size_t i = 0; i < n; ++i) out << p.ids()[i] << '\n';
  out << "</DataArray>\n<DataArray type=\"Float64\" Name=\"velocity\" NumberOfComponents=\"3\" "
         "format=\"ascii\">\n";
  vector3([&](std::size_t i) { return p.velocities()[i]; });
  out << "</DataArray>\n<DataArray type=\"Float64\" Name=\"force\" NumberOfComponents=\"3\" "
         "format=\"ascii\">\n";
  vector3([&](std::size_t i) { return p.forces()[i]; });
  if constexpr (requires { p.angular_velocities(); }) {
    // particles that turn: ω as a 3-vector (about z in 2D)
    out << "</DataArray>\n<DataArray type=\"Float64\" Name=\"angular_velocity\" "
           "NumberOfComponents=\"3\" format=\"ascii\">\n";
    for (std::size_t i = 0; i < n; ++i) {
      const auto& w = p.angular_velocities()[i];
      if constexpr (D == 2) {
        out << "0 0 " << detail::exact(double(w)) << '\n';
      } else {
        out << detail::exact(double(w[0])) << ' ' << detail::exact(double(w[1])) << ' '
            << detail::exact(double(w[2])) << '\n';
      }
    }
  }
  out << "</DataArray>\n</PointData>\n<Points>\n<DataArray type=\"Float64\" "
         "NumberOfComponents=\"3\" format=\"ascii\">\n";
  vector3([&](std::size_t i) { return box.wrap(p.positions()[i]); });
  out << "</DataArray>\n</Points>\n<Cells>\n<DataArray type=\"Int64\" Name=\"connectivity\" "
         "format=\"ascii\">\n";
  for (std::size_t i = 0; i < n; ++i) out << i << '\n';
  out << "</DataArray>\n<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n";
  for (std::size_t i = 0; i < n; ++i) out << i + 1 << '\n';
  out << "</DataArray>\n<DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">\n";
  for (std::size_t i = 0; i < n; ++i) out << "1\n";  // VTK_VERTEX
  out << "</DataArray>\n</Cells>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n";
  if (!out) throw run_error("writing '" + path + "' failed");
}

/// A ParaView collection of snapshots (file name relative to the .pvd, time).
inline void write_pvd(const std::string& path,
                      const std::vector<std::pair<std::string, double>>& snapshots) {
  std::ofstream out(path);
  if (!out) throw run_error("cannot write '" + path + "'");
  out << "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n<Collection>\n";
  for (const auto& [file, time] : snapshots)
    out << "<DataSet timestep=\"" << detail::exact(time) << "\" file=\"" << file << "\"/>\n";
  out << "</Collection>\n</VTKFile>\n";
}

}  // namespace granum::io
