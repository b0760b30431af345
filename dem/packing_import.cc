#include "dem/packing_import.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <numeric>
#include <sstream>
#include <tuple>

#include "common/errors.h"
#include "dem/io.h"

namespace demfem::dem {
namespace {

// What a text reader found: centres and radii as written, the line of each sphere, and the box
// where the format carries one.
struct RawPacking {
  std::vector<Vec3> position;
  std::vector<double> radius;
  std::vector<long> line;
  bool has_box = false;
  Vec3 lower, upper;
};

std::string vector_text(Vec3 v) {
  std::ostringstream s;
  s << "(" << v.x << ", " << v.y << ", " << v.z << ")";
  return s.str();
}

[[noreturn]] void refuse(const std::string& path, long line, const std::string& message) {
  throw FileError(path + ":" + std::to_string(line) + ": " + message);
}

// Fields separated by white space, commas or semicolons (CSV, TSV and YADE's tabs alike).
std::vector<std::string> split_fields(const std::string& line) {
  std::vector<std::string> fields;
  std::string current;
  for (char c : line) {
    if (std::isspace(static_cast<unsigned char>(c)) || c == ',' || c == ';') {
      if (!current.empty()) fields.push_back(current);
      current.clear();
    } else {
      current += c;
    }
  }
  if (!current.empty()) fields.push_back(current);
  return fields;
}

bool parse_number(const std::string& text, double& value) {
  const char* begin = text.c_str();
  char* end = nullptr;
  value = std::strtod(begin, &end);
  return end != begin && *end == '\0' && std::isfinite(value);
}

std::string lower_case(std::string s) {
  for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string trimmed(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

// Which columns hold x, y, z and the size, and whether the size is a diameter.
struct Columns {
  int x = 0, y = 1, z = 2, size = 3;
  bool diameter = false;
  int needed() const { return std::max({x, y, z, size}) + 1; }
};

// YADE's export.textExt formats (its first line, "#format NAME").
bool yade_columns(const std::string& format, Columns& c) {
  if (format == "x_y_z_r" || format == "x_y_z_r_matId" || format == "x_y_z_r_attrs") {
    c = Columns{};
    return true;
  }
  if (format == "id_x_y_z_r_matId") {
    c = Columns{1, 2, 3, 4, false};
    return true;
  }
  return false;
}

// A header row of named columns: x, y, z and one of r / radius / rad or d / diameter.
Columns header_columns(const std::string& path, long line, const std::vector<std::string>& names) {
  Columns c{-1, -1, -1, -1, false};
  for (int k = 0; k < int(names.size()); ++k) {
    const std::string n = lower_case(names[std::size_t(k)]);
    if (n == "x") c.x = k;
    if (n == "y") c.y = k;
    if (n == "z") c.z = k;
    if (n == "r" || n == "radius" || n == "rad") c.size = k, c.diameter = false;
    if (n == "d" || n == "diameter" || n == "diam") c.size = k, c.diameter = true;
  }
  if (c.x < 0 || c.y < 0 || c.z < 0 || c.size < 0)
    refuse(
        path,
        line, "header row must name columns x, y, z and r (or radius, d, diameter); got \"" + [&] {
          std::string all;
          for (const auto& n : names) all += (all.empty() ? "" : " ") + n;
          return all;
        }() + "\"");
  return c;
}

void read_sphere(const std::string& path, long line, const std::vector<std::string>& fields,
                 const Columns& c, RawPacking& raw) {
  if (int(fields.size()) < c.needed())
    refuse(path, line,
           "expected at least " + std::to_string(c.needed()) + " columns (x y z r), got " +
               std::to_string(fields.size()));
  double v[4];
  const int column[4] = {c.x, c.y, c.z, c.size};
  for (int k = 0; k < 4; ++k)
    if (!parse_number(fields[std::size_t(column[k])], v[k]))
      refuse(path, line,
             "column " + std::to_string(column[k] + 1) + " is not a finite number: \"" +
                 fields[std::size_t(column[k])] + "\"");
  raw.position.push_back({v[0], v[1], v[2]});
  raw.radius.push_back(c.diameter ? 0.5 * v[3] : v[3]);
  raw.line.push_back(line);
}

RawPacking read_text(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw FileError(path + ": cannot be read");
  RawPacking raw;
  Columns columns;
  bool first_row = true;
  std::string text;
  for (long line = 1; std::getline(in, text); ++line) {
    const std::string t = trimmed(text);
    if (t.empty()) continue;
    if (t[0] == '#') {
      if (t.rfind("#format", 0) == 0 && first_row) {
        const std::string format = trimmed(t.substr(7));
        if (!yade_columns(format, columns))
          refuse(path, line,
                 "unknown YADE text format \"" + format +
                     "\" (x_y_z_r, x_y_z_r_matId, x_y_z_r_attrs, id_x_y_z_r_matId)");
      }
      continue;
    }
    const std::vector<std::string> fields = split_fields(t);
    double probe = 0;
    if (first_row && !parse_number(fields[0], probe)) {
      columns = header_columns(path, line, fields);
      first_row = false;
      continue;
    }
    first_row = false;
    read_sphere(path, line, fields, columns, raw);
  }
  return raw;
}

// LAMMPS / LIGGGHTS `dump custom`: ITEM blocks; the last snapshot in the file is the packing.
RawPacking read_lammps(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw FileError(path + ": cannot be read");
  RawPacking raw;
  long line = 0;
  std::string text;
  auto next = [&](const char* what) {
    if (!std::getline(in, text))
      refuse(path, line + 1, std::string("the file ends where ") + what + " should be");
    ++line;
    return trimmed(text);
  };
  long atoms = -1;
  bool have_box = false;
  while (std::getline(in, text)) {
    ++line;
    const std::string t = trimmed(text);
    if (t.empty()) continue;
    if (t.rfind("ITEM:", 0) != 0) refuse(path, line, "expected an ITEM: line, got \"" + t + "\"");
    const std::string item = trimmed(t.substr(5));
    if (item == "TIMESTEP") {
      next("the timestep");
      raw = RawPacking{};
      atoms = -1;
      have_box = false;
    } else if (item == "NUMBER OF ATOMS") {
      const std::string n = next("the number of atoms");
      double v = 0;
      if (!parse_number(n, v) || v < 0 || v != std::floor(v) || v > 1e9)
        refuse(path, line, "the number of atoms must be a non-negative integer, got \"" + n + "\"");
      atoms = long(v);
    } else if (item.rfind("BOX BOUNDS", 0) == 0) {
      if (item.find("xy") != std::string::npos)
        refuse(path, line, "a triclinic box (xy xz yz tilts) is not a specimen box");
      for (int k = 0; k < 3; ++k) {
        const std::vector<std::string> f = split_fields(next("the box bounds"));
        double lo = 0, hi = 0;
        if (f.size() < 2 || !parse_number(f[0], lo) || !parse_number(f[1], hi) || !(hi > lo))
          refuse(path, line, "box bounds must be two numbers lo < hi");
        raw.lower[k] = lo;
        raw.upper[k] = hi;
      }
      have_box = true;
    } else if (item.rfind("ATOMS", 0) == 0) {
      if (atoms < 0) refuse(path, line, "ITEM: ATOMS before ITEM: NUMBER OF ATOMS");
      if (!have_box) refuse(path, line, "ITEM: ATOMS before ITEM: BOX BOUNDS");
      const std::vector<std::string> names = split_fields(item.substr(5));
      int id = -1, size = -1, pos[3] = {-1, -1, -1};
      bool scaled[3] = {false, false, false}, diameter = false;
      for (int k = 0; k < int(names.size()); ++k) {
        const std::string& n = names[std::size_t(k)];
        if (n == "id") id = k;
        if (n == "radius") size = k, diameter = false;
        if (n == "diameter") size = k, diameter = true;
        for (int a = 0; a < 3; ++a) {
          const std::string axis(1, char('x' + a));
          if (n == axis || n == axis + "u") pos[a] = k, scaled[a] = false;
          if (n == axis + "s" || n == axis + "su") pos[a] = k, scaled[a] = true;
        }
      }
      if (pos[0] < 0 || pos[1] < 0 || pos[2] < 0 || size < 0)
        refuse(path, line,
               "ITEM: ATOMS must list x y z (or xs ys zs, xu yu zu) and radius or "
               "diameter");
      raw.position.clear(), raw.radius.clear(), raw.line.clear();
      std::vector<double> ids;
      for (long a = 0; a < atoms; ++a) {
        const std::vector<std::string> f = split_fields(next("an atom"));
        if (f.size() < names.size())
          refuse(path, line,
                 "expected " + std::to_string(names.size()) + " columns, got " +
                     std::to_string(f.size()));
        double v[5] = {0, 0, 0, 0, 0};
        const int column[5] = {pos[0], pos[1], pos[2], size, id < 0 ? size : id};
        for (int k = 0; k < 5; ++k)
          if (!parse_number(f[std::size_t(column[k])], v[k]))
            refuse(path, line,
                   "column " + names[std::size_t(column[k])] + " is not a finite number: \"" +
                       f[std::size_t(column[k])] + "\"");
        Vec3 x{v[0], v[1], v[2]};
        for (int k = 0; k < 3; ++k)
          if (scaled[k]) x[k] = raw.lower[k] + x[k] * (raw.upper[k] - raw.lower[k]);
        raw.position.push_back(x);
        raw.radius.push_back(diameter ? 0.5 * v[3] : v[3]);
        raw.line.push_back(line);
        ids.push_back(v[4]);
      }
      if (id >= 0) {  // dumps are written in any order: the packing is ordered by atom id
        std::vector<std::size_t> order(ids.size());
        std::iota(order.begin(), order.end(), 0);
        std::stable_sort(order.begin(), order.end(),
                         [&](std::size_t a, std::size_t b) { return ids[a] < ids[b]; });
        for (std::size_t k = 1; k < order.size(); ++k)
          if (ids[order[k]] == ids[order[k - 1]])
            refuse(path, raw.line[order[k]],
                   "atom id repeats line " + std::to_string(raw.line[order[k - 1]]));
        RawPacking sorted = raw;
        for (std::size_t k = 0; k < order.size(); ++k) {
          sorted.position[k] = raw.position[order[k]];
          sorted.radius[k] = raw.radius[order[k]];
          sorted.line[k] = raw.line[order[k]];
        }
        raw = std::move(sorted);
      }
    } else {
      refuse(path, line, "unknown item \"ITEM: " + item + "\"");
    }
  }
  if (!have_box) throw FileError(path + ": a LAMMPS dump without ITEM: BOX BOUNDS");
  raw.has_box = true;
  return raw;
}

// The checks read_packing makes, each naming the sphere's line.
void check_raw(const std::string& path, const Packing& p, const std::vector<long>& line) {
  if (p.size() == 0) throw FileError(path + ": packing has no spheres");
  const double slack = 1e-9 * std::max({p.box.size.x, p.box.size.y, p.box.size.z});
  for (std::size_t s = 0; s < p.size(); ++s) {
    if (!(p.radius[s] > 0))
      refuse(path, line[s], "radius " + std::to_string(p.radius[s]) + " (must be > 0)");
    for (int k = 0; k < 3; ++k)
      if (p.position[s][k] < -slack || p.position[s][k] > p.box.size[k] + slack)
        refuse(path, line[s],
               "centre " + vector_text(p.position[s]) + " (box frame) lies outside the box " +
                   vector_text(p.box.size));
  }
  std::vector<std::size_t> order(p.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    const Vec3 &x = p.position[a], &y = p.position[b];
    return std::tie(x.x, x.y, x.z) < std::tie(y.x, y.y, y.z);
  });
  for (std::size_t k = 1; k < order.size(); ++k)
    if (norm(p.position[order[k]] - p.position[order[k - 1]]) <= 1e-12 * p.radius[order[k]])
      refuse(path, line[order[k]], "same centre as line " + std::to_string(line[order[k - 1]]));
}

bool same_box(Vec3 a, Vec3 b) {
  for (int k = 0; k < 3; ++k)
    if (std::abs(a[k] - b[k]) > 1e-9 * std::max(std::abs(a[k]), std::abs(b[k]))) return false;
  return true;
}

void require_same_box(const std::string& path, Vec3 file_box, const std::optional<Vec3>& scene) {
  if (scene && !same_box(file_box, *scene))
    throw InputError("specimen.size", vector_text(*scene) + " does not match the box " +
                                          vector_text(file_box) + " of packing file " + path);
}

}  // namespace

PackingFormat detect_packing_format(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw FileError(path + ": cannot be read");
  char head[8] = {};
  in.read(head, 8);
  static const char hdf5_signature[8] = {'\x89', 'H', 'D', 'F', '\r', '\n', '\x1a', '\n'};
  if (in.gcount() == 8 && std::memcmp(head, hdf5_signature, 8) == 0) return PackingFormat::hdf5;
  in.clear();
  in.seekg(0);
  std::string text;
  while (std::getline(in, text)) {
    const std::string t = trimmed(text);
    if (t.empty()) continue;
    return t.rfind("ITEM:", 0) == 0 ? PackingFormat::lammps : PackingFormat::text;
  }
  return PackingFormat::text;
}

const char* format_name(PackingFormat format) {
  switch (format) {
    case PackingFormat::hdf5:
      return "hdf5";
    case PackingFormat::lammps:
      return "lammps";
    case PackingFormat::text:
      break;
  }
  return "text";
}

void packing_extent(const Packing& packing, Vec3& lower, Vec3& upper) {
  for (int k = 0; k < 3; ++k) {
    lower[k] = INFINITY;
    upper[k] = -INFINITY;
  }
  for (std::size_t s = 0; s < packing.size(); ++s)
    for (int k = 0; k < 3; ++k) {
      lower[k] = std::min(lower[k], packing.position[s][k] - packing.radius[s]);
      upper[k] = std::max(upper[k], packing.position[s][k] + packing.radius[s]);
    }
}

ImportedPacking import_packing(const std::string& path, const std::optional<Vec3>& scene_box) {
  ImportedPacking out;
  out.format = detect_packing_format(path);
  if (out.format == PackingFormat::hdf5) {
    out.packing = read_packing(path);
    out.box_source = "file";
    require_same_box(path, out.packing.box.size, scene_box);
    return out;
  }
  const RawPacking raw = out.format == PackingFormat::lammps ? read_lammps(path) : read_text(path);
  if (raw.position.empty()) throw FileError(path + ": packing has no spheres");
  Packing& p = out.packing;
  p.kind = "file";
  p.position = raw.position;
  p.radius = raw.radius;
  for (std::size_t s = 0; s < p.size(); ++s)
    if (!(p.radius[s] > 0))
      refuse(path, raw.line[s], "radius " + std::to_string(p.radius[s]) + " (must be > 0)");
  Vec3 lower, upper;
  if (raw.has_box) {
    lower = raw.lower;
    upper = raw.upper;
    out.box_source = "file";
    require_same_box(path, upper - lower, scene_box);
  } else {
    packing_extent(p, lower, upper);
    out.box_source = "extent";
    if (scene_box) {  // the scene's box, centred on the extent
      const Vec3 centre = 0.5 * (lower + upper);
      lower = centre - 0.5 * *scene_box;
      upper = centre + 0.5 * *scene_box;
      out.box_source = "scene";
    }
  }
  p.box.size = upper - lower;
  out.shift = -1.0 * lower;
  for (Vec3& x : p.position) x = x + out.shift;
  check_raw(path, p, raw.line);
  return out;
}

}  // namespace demfem::dem
