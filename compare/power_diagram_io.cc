// HDF5 layout "Power-diagram areas" of docs/formats.md. The per-file diagnostics (invariant
// errors, counts, timings) go into attributes of "/" so that a reader can judge the file alone.
#include <cstdio>
#include <exception>
#include <string>

#include "common/atomic_file.h"
#include "common/errors.h"
#include "common/h5file.h"
#include "compare/power_diagram.h"

namespace demfem::compare {
namespace {

struct Scalar {
  const char* name;
  double PowerDiagram::*field;
};
constexpr Scalar scalars[] = {
    {"volume_error", &PowerDiagram::volume_error},
    {"wall_area_error", &PowerDiagram::wall_area_error},
    {"build_seconds", &PowerDiagram::build_seconds},
    {"area_seconds", &PowerDiagram::area_seconds},
    {"wall_seconds", &PowerDiagram::wall_seconds},
};
struct Count {
  const char* name;
  std::int64_t PowerDiagram::*field;
};
constexpr Count counts[] = {
    {"hidden_count", &PowerDiagram::hidden_count},
    {"mirror_count", &PowerDiagram::mirror_count},
    {"dropped_faces", &PowerDiagram::dropped_faces},
    {"cut_cells", &PowerDiagram::cut_cells},
};

}  // namespace

void write_power_diagram(const std::string& h5_path, const PowerDiagram& d) {
  const std::size_t n = d.cell_volume.size();
  if (d.wall_area.size() != n || d.face_area.size() != n || d.face_count.size() != n ||
      d.hidden.size() != n)
    throw std::invalid_argument("write_power_diagram: per-sphere arrays differ in length");
  AtomicPath out(h5_path);
  {
    h5::File f(out.temporary(), h5::File::Mode::create_truncate);
    std::vector<std::int64_t> pairs;
    std::vector<double> area;
    pairs.reserve(2 * d.faces.size());
    area.reserve(d.faces.size());
    for (const PowerFace& face : d.faces) {
      pairs.push_back(face.i);
      pairs.push_back(face.j);
      area.push_back(face.area);
    }
    f.write("/faces/pairs", pairs, {d.faces.size(), 2});
    f.write("/faces/area", area, {d.faces.size()});
    f.write("/spheres/cell_volume", d.cell_volume, {n});
    f.write("/spheres/wall_area", d.wall_area, {n});
    if (d.wall_area_by_plane.size() == n) {
      std::vector<double> planes;
      planes.reserve(6 * n);
      for (const auto& w : d.wall_area_by_plane) planes.insert(planes.end(), w.begin(), w.end());
      f.write("/spheres/wall_area_by_plane", planes, {n, 6});
    }
    f.write("/spheres/face_area", d.face_area, {n});
    f.write("/spheres/face_count", d.face_count, {n});
    f.write("/spheres/hidden", std::vector<std::int64_t>(d.hidden.begin(), d.hidden.end()), {n});
    f.write_attribute("/", "box", std::vector<double>(d.box.begin(), d.box.end()));
    for (const Scalar& s : scalars)
      f.write_attribute("/", s.name, std::vector<double>{d.*(s.field)});
    for (const Count& c : counts)
      f.write_attribute("/", c.name, std::vector<double>{static_cast<double>(d.*(c.field))});
    f.write_attribute("/", "invariants_ok", std::vector<double>{d.invariants_ok ? 1.0 : 0.0});
    f.write_attribute("/", "diagnostics",
                      d.diagnostics.empty() ? std::string("ok") : d.diagnostics);
  }  // closed before the rename
  out.commit();
}

PowerDiagram read_power_diagram(const std::string& h5_path) {
  PowerDiagram d;
  try {
    h5::File f(h5_path, h5::File::Mode::read);
    auto need = [&](const std::string& name) {
      if (!f.exists(name)) throw FileError(h5_path + ": missing " + name + " (not an areas file?)");
    };
    for (const char* name :
         {"/faces/pairs", "/faces/area", "/spheres/cell_volume", "/spheres/wall_area",
          "/spheres/face_area", "/spheres/face_count", "/spheres/hidden"})
      need(name);
    const std::vector<std::int64_t> pairs = f.read_integers("/faces/pairs");
    const std::vector<double> area = f.read_doubles("/faces/area");
    d.cell_volume = f.read_doubles("/spheres/cell_volume");
    d.wall_area = f.read_doubles("/spheres/wall_area");
    d.face_area = f.read_doubles("/spheres/face_area");
    d.face_count = f.read_integers("/spheres/face_count");
    const std::vector<std::int64_t> hidden = f.read_integers("/spheres/hidden");
    const std::size_t n = d.cell_volume.size();
    if (pairs.size() != 2 * area.size())
      throw FileError(h5_path + ": /faces/pairs has " + std::to_string(pairs.size()) +
                      " entries for " + std::to_string(area.size()) + " areas");
    if (d.wall_area.size() != n || d.face_area.size() != n || d.face_count.size() != n ||
        hidden.size() != n)
      throw FileError(h5_path + ": /spheres datasets differ in length");
    d.faces.reserve(area.size());
    for (std::size_t m = 0; m < area.size(); ++m) {
      const std::int64_t i = pairs[2 * m], j = pairs[2 * m + 1];
      if (i < 0 || j <= i || j >= static_cast<std::int64_t>(n))
        throw FileError(h5_path + ": /faces/pairs row " + std::to_string(m) +
                        " is not a pair i < j < " + std::to_string(n));
      d.faces.push_back({i, j, area[m]});
    }
    // Files written before the split by plane lack it: the platen wall bonds then cannot be
    // built from them (the DEM stage says so), everything else can.
    if (f.exists("/spheres/wall_area_by_plane")) {
      const std::vector<double> planes = f.read_doubles("/spheres/wall_area_by_plane");
      if (planes.size() != 6 * n)
        throw FileError(h5_path + ": /spheres/wall_area_by_plane has " +
                        std::to_string(planes.size()) + " values for " + std::to_string(n) +
                        " spheres (6 each)");
      d.wall_area_by_plane.resize(n);
      for (std::size_t i = 0; i < n; ++i)
        for (int k = 0; k < 6; ++k) d.wall_area_by_plane[i][std::size_t(k)] = planes[6 * i + k];
    }
    d.hidden.assign(hidden.begin(), hidden.end());
    d.hidden_count = 0;
    for (std::int64_t h : hidden) d.hidden_count += h != 0;
    if (f.has_attribute("/", "box")) {
      const std::vector<double> box = f.read_attribute_doubles("/", "box");
      if (box.size() != 3) throw FileError(h5_path + ": attribute /:box must have 3 values");
      d.box = {box[0], box[1], box[2]};
    }
    for (const Scalar& s : scalars)
      if (f.has_attribute("/", s.name)) {
        const auto v = f.read_attribute_doubles("/", s.name);
        if (!v.empty()) d.*(s.field) = v[0];
      }
    for (const Count& c : counts)
      if (f.has_attribute("/", c.name)) {
        const auto v = f.read_attribute_doubles("/", c.name);
        if (!v.empty()) d.*(c.field) = static_cast<std::int64_t>(v[0]);
      }
    if (f.has_attribute("/", "invariants_ok"))
      d.invariants_ok = f.read_attribute_doubles("/", "invariants_ok").at(0) != 0;
    if (f.has_attribute("/", "diagnostics")) {
      d.diagnostics = f.read_attribute_string("/", "diagnostics");
      if (d.diagnostics == "ok") d.diagnostics.clear();
    }
  } catch (const FileError&) {
    throw;
  } catch (const std::exception& e) {
    // h5::Error already names the file; keep the message on one line.
    std::string what = e.what();
    for (char& ch : what)
      if (ch == '\n') ch = ' ';
    throw FileError(what.rfind(h5_path, 0) == 0 ? what : h5_path + ": " + what);
  }
  return d;
}

}  // namespace demfem::compare
