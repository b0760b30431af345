#include "apps/foreign_compare.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "common/errors.h"
#include "common/h5file.h"
#include "dem/area_models.h"
#include "dem/contact_law.h"
#include "dem/explicit_solver.h"
#include "dem/io.h"
#include "dem/measure.h"
#include "dem/ucs_model.h"

namespace demfem {
namespace {

using nlohmann::json;

struct ForeignResult {
  std::vector<Vec3> position, displacement;
  std::vector<double> radius;
  std::vector<SymTensor> stress;  // empty if the file has none
  double E = 0, nu = 0, strain = 0;
  double reaction = std::nan("");  // mean compressive platen force, N (optional)
  std::string code = "unknown";
  // Optional bond forces: the pair (indices of the result's spheres) and the force sphere j
  // exerts on sphere i, N; where each came from (a text line, or an HDF5 row) for messages.
  std::vector<std::array<std::int64_t, 2>> bond_pair;
  std::vector<Vec3> bond_force;
  std::vector<std::string> bond_origin;
};

std::string text(Vec3 v) {
  std::ostringstream s;
  s.precision(9);
  s << "(" << v.x << ", " << v.y << ", " << v.z << ")";
  return s.str();
}

double required_attribute(const h5::File& f, const std::string& path, const char* name) {
  if (!f.has_attribute("/", name))
    throw FileError(path + ": no attribute " + name + " (the foreign layout needs E, nu, strain)");
  const std::vector<double> v = f.read_attribute_doubles("/", name);
  if (v.size() != 1 || !std::isfinite(v[0]))
    throw FileError(path + ": attribute " + name + " must be one finite number");
  return v[0];
}

ForeignResult read_foreign_hdf5(const std::string& path) {
  ForeignResult r;
  try {
    h5::File f(path, h5::File::Mode::read);
    auto vectors = [&](const char* name) {
      const auto shape = f.shape(name);
      if (shape.size() != 2 || shape[1] != 3)
        throw FileError(path + ": " + name + " must have shape (N, 3)");
      return unflatten_vectors(f.read_doubles(name));
    };
    r.position = vectors("/spheres/position");
    r.displacement = vectors("/spheres/displacement");
    r.radius = f.read_doubles("/spheres/radius");
    const std::size_t n = r.position.size();
    if (r.displacement.size() != n || r.radius.size() != n)
      throw FileError(path +
                      ": /spheres/position, /spheres/displacement and /spheres/radius "
                      "must have the same length");
    if (f.exists("/spheres/stress")) {
      const auto shape = f.shape("/spheres/stress");
      const std::vector<double> s = f.read_doubles("/spheres/stress");
      if (shape.size() != 2 || shape[0] != n || (shape[1] != 9 && shape[1] != 6))
        throw FileError(path + ": /spheres/stress must have shape (N, 9) or (N, 6)");
      r.stress.resize(n);
      for (std::size_t i = 0; i < n; ++i) {
        const double* t = &s[i * shape[1]];
        r.stress[i] = shape[1] == 9 ? SymTensor{t[0], t[4], t[8], t[5], t[2], t[1]}
                                    : SymTensor{t[0], t[1], t[2], t[3], t[4], t[5]};
      }
    }
    r.E = required_attribute(f, path, "E");
    r.nu = required_attribute(f, path, "nu");
    r.strain = required_attribute(f, path, "strain");
    if (f.has_attribute("/", "reaction")) r.reaction = required_attribute(f, path, "reaction");
    if (f.has_attribute("/", "code")) r.code = f.read_attribute_string("/", "code");
    if (f.exists("/bonds/pairs") || f.exists("/bonds/force")) {
      const auto pair_shape = f.shape("/bonds/pairs"), force_shape = f.shape("/bonds/force");
      if (pair_shape.size() != 2 || pair_shape[1] != 2 || force_shape.size() != 2 ||
          force_shape[1] != 3 || force_shape[0] != pair_shape[0])
        throw FileError(path + ": /bonds/pairs must have shape (M, 2) and /bonds/force (M, 3)");
      const std::vector<std::int64_t> pairs = f.read_integers("/bonds/pairs");
      r.bond_force = unflatten_vectors(f.read_doubles("/bonds/force"));
      for (std::size_t b = 0; b < r.bond_force.size(); ++b) {
        r.bond_pair.push_back({pairs[2 * b], pairs[2 * b + 1]});
        r.bond_origin.push_back("/bonds row " + std::to_string(b));
      }
    }
  } catch (const h5::Error& e) {
    throw FileError(e.what());
  }
  return r;
}

// ---- The text layout (docs/formats.md, "Foreign DEM results") --------------------------------

// One line's fields: '#' starts a comment; spaces, tabs and commas separate.
std::vector<std::string> fields_of(std::string line) {
  if (const auto hash = line.find('#'); hash != std::string::npos) line.resize(hash);
  for (char& c : line)
    if (c == ',' || c == '\t' || c == '\r') c = ' ';
  std::istringstream in(line);
  std::vector<std::string> fields;
  for (std::string f; in >> f;) fields.push_back(f);
  return fields;
}

class TextReader {
 public:
  explicit TextReader(std::string path) : path_(std::move(path)) {}

  [[noreturn]] void fail(long line, const std::string& what) const {
    throw FileError(path_ + ":" + std::to_string(line) + ": " + what);
  }

  double number(long line, const std::string& column, const std::string& field) const {
    char* end = nullptr;
    const double x = std::strtod(field.c_str(), &end);
    if (field.empty() || *end != '\0')
      fail(line, "column '" + column + "': '" + field + "' is not a number");
    if (!std::isfinite(x)) fail(line, "column '" + column + "': " + field + " is not finite");
    return x;
  }

  std::int64_t index(long line, const std::string& column, const std::string& field) const {
    char* end = nullptr;
    errno = 0;
    const long long k = std::strtoll(field.c_str(), &end, 10);
    if (field.empty() || *end != '\0' || errno != 0 || k < 0)
      fail(line, "column '" + column + "': '" + field + "' is not a sphere index (0, 1, ...)");
    return k;
  }

 private:
  std::string path_;
};

// The header line's columns: each name to its position; unknown or repeated names refused.
std::map<std::string, std::size_t> columns_of(const TextReader& in, long line,
                                              const std::vector<std::string>& fields,
                                              const std::set<std::string>& known) {
  std::map<std::string, std::size_t> columns;
  for (std::size_t k = 1; k < fields.size(); ++k) {
    const std::string name = fields[k] == "r" ? "radius" : fields[k];
    if (known.count(name) == 0) {
      std::string list;
      for (const auto& n : known) list += (list.empty() ? "" : " ") + n;
      in.fail(line,
              "unknown column '" + fields[k] + "' of '" + fields[0] + "' (known: " + list + ")");
    }
    if (!columns.emplace(name, k - 1).second)
      in.fail(line, "column '" + fields[k] + "' given twice");
  }
  return columns;
}

ForeignResult read_foreign_text(const std::string& path) {
  std::ifstream file(path);
  if (!file) throw FileError(path + ": cannot be read");
  const TextReader in(path);
  ForeignResult r;
  static const std::vector<std::string> stress6 = {"sxx", "syy", "szz", "syz", "sxz", "sxy"},
                                        stress9 = {"sxx", "sxy", "sxz", "syx", "syy",
                                                   "syz", "szx", "szy", "szz"};
  std::set<std::string> sphere_known = {"id", "x", "y", "z", "radius", "ux", "uy", "uz"};
  sphere_known.insert(stress9.begin(), stress9.end());
  const std::set<std::string> bond_known = {"i", "j", "fx", "fy", "fz"};
  std::set<std::string> attributes;
  enum class Section { attributes, spheres, bonds } section = Section::attributes;
  std::map<std::string, std::size_t> columns;
  bool stress = false, ids = false;
  std::vector<long> sphere_line;    // the line each sphere came from (by index)
  std::vector<std::int64_t> id_of;  // the id column, in row order
  long line_number = 0, spheres_line = 0;
  auto column = [&](long line, const std::vector<std::string>& f, const char* name) {
    return in.number(line, name, f[columns.at(name)]);
  };
  for (std::string line; std::getline(file, line);) {
    ++line_number;
    const std::vector<std::string> f = fields_of(line);
    if (f.empty()) continue;
    if (f[0] == "spheres" || f[0] == "bonds") {
      const bool spheres = f[0] == "spheres";
      if (spheres ? section != Section::attributes : section != Section::spheres)
        in.fail(line_number,
                spheres ? "a second 'spheres' section" : "'bonds' must follow the 'spheres' rows");
      columns = columns_of(in, line_number, f, spheres ? sphere_known : bond_known);
      const std::vector<std::string> required =
          spheres ? std::vector<std::string>{"x", "y", "z", "radius", "ux", "uy", "uz"}
                  : std::vector<std::string>{"i", "j", "fx", "fy", "fz"};
      for (const auto& name : required)
        if (columns.count(name) == 0)
          in.fail(line_number, "'" + f[0] + "' has no column '" + name + "'");
      if (spheres) {
        std::size_t given = 0;
        for (const auto& name : stress9) given += columns.count(name);
        const bool six = given == 6 && std::all_of(stress6.begin(), stress6.end(),
                                                   [&](auto& n) { return columns.count(n) > 0; });
        if (given != 0 && given != 9 && !six)
          in.fail(line_number,
                  "stress columns must be sxx syy szz syz sxz sxy, or all nine sxx ... szz (" +
                      std::to_string(given) + " given)");
        stress = given > 0;
        ids = columns.count("id") > 0;
        spheres_line = line_number;
      }
      section = spheres ? Section::spheres : Section::bonds;
      continue;
    }
    if (section == Section::attributes) {
      const std::string& name = f[0];
      if (name != "E" && name != "nu" && name != "strain" && name != "reaction" && name != "code")
        in.fail(line_number, "unknown entry '" + name +
                                 "' (expected E, nu, strain, reaction, code, then 'spheres')");
      if (!attributes.insert(name).second) in.fail(line_number, "'" + name + "' given twice");
      if (f.size() < 2) in.fail(line_number, "'" + name + "' has no value");
      if (name == "code") {  // the rest of the line, its fields joined by one space
        r.code = f[1];
        for (std::size_t k = 2; k < f.size(); ++k) r.code += " " + f[k];
        continue;
      }
      if (f.size() != 2) in.fail(line_number, "'" + name + "' takes one number");
      const double x = in.number(line_number, name, f[1]);
      (name == "E" ? r.E : name == "nu" ? r.nu : name == "strain" ? r.strain : r.reaction) = x;
      continue;
    }
    if (f.size() != columns.size())
      in.fail(line_number, std::to_string(f.size()) + " fields, the header has " +
                               std::to_string(columns.size()));
    if (section == Section::spheres) {
      r.position.push_back(
          {column(line_number, f, "x"), column(line_number, f, "y"), column(line_number, f, "z")});
      r.radius.push_back(column(line_number, f, "radius"));
      r.displacement.push_back({column(line_number, f, "ux"), column(line_number, f, "uy"),
                                column(line_number, f, "uz")});
      if (stress)  // nine columns: the upper triangle, as the HDF5 layout's (N, 9) is read
        r.stress.push_back({column(line_number, f, "sxx"), column(line_number, f, "syy"),
                            column(line_number, f, "szz"), column(line_number, f, "syz"),
                            column(line_number, f, "sxz"), column(line_number, f, "sxy")});
      if (ids) id_of.push_back(in.index(line_number, "id", f[columns.at("id")]));
      sphere_line.push_back(line_number);
    } else {
      r.bond_pair.push_back({in.index(line_number, "i", f[columns.at("i")]),
                             in.index(line_number, "j", f[columns.at("j")])});
      r.bond_force.push_back({column(line_number, f, "fx"), column(line_number, f, "fy"),
                              column(line_number, f, "fz")});
      r.bond_origin.push_back("line " + std::to_string(line_number));
    }
  }
  for (const char* name : {"E", "nu", "strain"})
    if (attributes.count(name) == 0)
      throw FileError(path + ": no '" + std::string(name) +
                      "' line (the foreign layout needs E, nu, strain)");
  if (spheres_line == 0) throw FileError(path + ": no 'spheres' header line");
  if (r.position.empty()) in.fail(spheres_line, "'spheres' has no rows");
  if (ids) {
    // Rows in any order: each id 0..N-1 once, placed at its index.
    const std::size_t n = r.position.size();
    std::vector<long> placed(n, 0);
    ForeignResult sorted = r;
    for (std::size_t row = 0; row < n; ++row) {
      const std::int64_t id = id_of[row];
      if (std::size_t(id) >= n)
        in.fail(sphere_line[row], "id " + std::to_string(id) + " is not below the " +
                                      std::to_string(n) + " spheres given");
      if (placed[std::size_t(id)] != 0)
        in.fail(sphere_line[row], "id " + std::to_string(id) + " given twice (first at line " +
                                      std::to_string(placed[std::size_t(id)]) + ")");
      placed[std::size_t(id)] = sphere_line[row];
      sorted.position[std::size_t(id)] = r.position[row];
      sorted.radius[std::size_t(id)] = r.radius[row];
      sorted.displacement[std::size_t(id)] = r.displacement[row];
      if (stress) sorted.stress[std::size_t(id)] = r.stress[row];
    }
    r = std::move(sorted);
  }
  return r;
}

// HDF5 by its signature (docs/formats.md), anything else as the text layout.
ForeignResult read_foreign(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw FileError(path + ": is a directory");
  if (std::filesystem::exists(path, ec) && !std::filesystem::is_regular_file(path, ec))
    throw FileError(path + ": is not a regular file");  // a device or a pipe never ends
  std::ifstream probe(path, std::ios::binary);
  if (!probe) throw FileError(path + ": cannot be read");
  char signature[8] = {};
  probe.read(signature, sizeof signature);
  const bool hdf5 = probe.gcount() == 8 && std::string(signature, 8) == "\x89HDF\r\n\x1a\n";
  ForeignResult r = hdf5 ? read_foreign_hdf5(path) : read_foreign_text(path);
  for (std::size_t i = 0; i < r.position.size(); ++i)
    for (int k = 0; k < 3; ++k)
      if (!std::isfinite(r.position[i][k]) || !std::isfinite(r.displacement[i][k]) ||
          !std::isfinite(r.radius[i]))
        throw FileError(path + ": sphere " + std::to_string(i) + " has a non-finite value");
  for (std::size_t i = 0; i < r.stress.size(); ++i)
    for (double x : {r.stress[i].xx, r.stress[i].yy, r.stress[i].zz, r.stress[i].yz, r.stress[i].xz,
                     r.stress[i].xy})
      if (!std::isfinite(x))
        throw FileError(path + ": sphere " + std::to_string(i) + " has a non-finite stress");
  for (std::size_t b = 0; b < r.bond_force.size(); ++b) {
    const auto [i, j] = r.bond_pair[b];
    if (i < 0 || j < 0 || std::size_t(i) >= r.position.size() ||
        std::size_t(j) >= r.position.size() || i == j)
      throw FileError(path + ": " + r.bond_origin[b] + ": bond (" + std::to_string(i) + ", " +
                      std::to_string(j) + ") does not join two of the " +
                      std::to_string(r.position.size()) + " spheres");
  }
  for (std::size_t b = 0; b < r.bond_force.size(); ++b)
    for (int k = 0; k < 3; ++k)
      if (!std::isfinite(r.bond_force[b][k]))
        throw FileError(path + ": " + r.bond_origin[b] + ": the bond force is not finite");
  return r;
}

bool close(double a, double b, double relative) {
  return std::abs(a - b) <= relative * std::max(std::abs(a), std::abs(b));
}

// The fingerprint: the result's centres, radii, material and strain are the scene's. Centres to
// 1e-4 R (a file written with 6 significant digits of a 0.5 m box keeps 1e-6 m).
void check_fingerprint(const std::string& path, const ForeignResult& r, const Scene& scene,
                       const dem::Packing& packing) {
  const std::string refuse = path + " does not belong to this scene: ";
  if (r.position.size() != packing.size())
    throw FileError(refuse + std::to_string(r.position.size()) + " spheres, the packing " +
                    std::to_string(packing.size()));
  for (std::size_t i = 0; i < packing.size(); ++i) {
    const double R = packing.radius[i];
    if (norm(r.position[i] - packing.position[i]) > 1e-4 * R || !close(r.radius[i], R, 1e-4))
      throw FileError(refuse + "sphere " + std::to_string(i) + " is at " + text(r.position[i]) +
                      ", the packing's at " + text(packing.position[i]));
  }
  if (!close(r.E, scene.material.E, 1e-6))
    throw FileError(refuse + "E = " + std::to_string(r.E) + " Pa, the scene's material.E " +
                    std::to_string(scene.material.E));
  if (!close(r.nu, scene.material.nu, 1e-6))
    throw FileError(refuse + "nu = " + std::to_string(r.nu) + ", the scene's material.nu " +
                    std::to_string(scene.material.nu));
  if (!close(r.strain, scene.load.strain, 1e-6))
    throw FileError(refuse + "strain = " + std::to_string(r.strain) + ", the scene's load.strain " +
                    std::to_string(scene.load.strain));
}

// The shortening the displacements show between the platen spheres, over the platens' gap: a
// result whose attributes were copied but whose field was not run at this strain is refused.
void check_shortening(const std::string& path, const ForeignResult& r, const dem::UcsModel& m,
                      double strain) {
  double top = 0, bottom = 0;
  long nt = 0, nb = 0;
  for (std::size_t i = 0; i < m.spheres(); ++i) {
    if (m.platen[i] > 0) top += r.displacement[i].z, ++nt;
    if (m.platen[i] < 0) bottom += r.displacement[i].z, ++nb;
  }
  if (nt == 0 || nb == 0) return;  // platens through the cells only: no driven sphere
  const double shown = -(top / double(nt) - bottom / double(nb)) / m.platen_gap;
  if (!close(shown, strain, 0.01))
    throw FileError(path + " does not belong to this scene: its platen spheres shorten by strain " +
                    std::to_string(shown) + ", the scene's load.strain is " +
                    std::to_string(strain));
}

// The foreign bond forces on the model's bonds, the fingerprint of the bonds: every bond of the
// scene given once and no other. Each force (on i, from j) is split at the bond's current normal
// n, as demfem's kernel does: F_i = F_t - F_n n, F_n compression positive.
void apply_bond_forces(const std::string& path, const ForeignResult& r, const dem::UcsModel& m,
                       dem::DemState& state) {
  const std::string refuse = path + " does not belong to this scene: ";
  auto key = [](std::int64_t i, std::int64_t j) {
    return (std::uint64_t(std::min(i, j)) << 32) | std::uint64_t(std::max(i, j));
  };
  std::map<std::uint64_t, std::size_t> bond_of;
  for (std::size_t b = 0; b < m.bonds.size(); ++b) bond_of[key(m.bonds.i[b], m.bonds.j[b])] = b;
  std::vector<char> given(m.bonds.size(), 0);
  for (std::size_t k = 0; k < r.bond_force.size(); ++k) {
    const auto [i, j] = r.bond_pair[k];
    const auto found = bond_of.find(key(i, j));
    const std::string pair = "(" + std::to_string(i) + ", " + std::to_string(j) + ")";
    if (found == bond_of.end())
      throw FileError(refuse + r.bond_origin[k] + ": " + pair +
                      " is not a bond of the scene's packing (packing.bond_tolerance)");
    const std::size_t b = found->second;
    if (given[b]++)
      throw FileError(path + ": " + r.bond_origin[k] + ": bond " + pair + " given twice");
    const Vec3 on_i = i < j ? r.bond_force[k] : -1.0 * r.bond_force[k];
    const Vec3 d =
        m.offset0(b) + state.u[std::size_t(m.bonds.j[b])] - state.u[std::size_t(m.bonds.i[b])];
    const Vec3 n = (1.0 / norm(d)) * d;
    state.normal_force[b] = -dot(on_i, n);
    state.tangential_force[b] = on_i + state.normal_force[b] * n;
  }
  for (std::size_t b = 0; b < m.bonds.size(); ++b)
    if (!given[b])
      throw FileError(refuse + "the scene's bond (" + std::to_string(m.bonds.i[b]) + ", " +
                      std::to_string(m.bonds.j[b]) + ") has no force (" +
                      std::to_string(r.bond_force.size()) + " bonds given, the packing has " +
                      std::to_string(m.bonds.size()) + ")");
}

// Eq. 10 sphere stresses from the foreign bond forces, for a result that gives none: each bond
// adds l n ⊗ F_i at both ends (l_j = −l_j n and F_j = −F_i give the same sign), over the
// sphere's Eq. 11 volume, as demfem's kernel does with the paper's (mean) symmetrisation. Wall
// bonds would carry no foreign force: a model with them gets nothing (empty).
std::vector<SymTensor> stresses_from_bond_forces(const dem::UcsModel& m,
                                                 const dem::DemState& state) {
  if (!m.wall_bonds.empty()) return {};
  std::vector<SymTensor> sum(m.spheres());
  for (std::size_t b = 0; b < m.bonds.size(); ++b) {
    const std::size_t i = std::size_t(m.bonds.i[b]), j = std::size_t(m.bonds.j[b]);
    const Vec3 d = m.offset0(b) + state.u[j] - state.u[i];
    const Vec3 n = (1.0 / norm(d)) * d;
    const Vec3 on_i = state.tangential_force[b] - state.normal_force[b] * n;
    sum[i] += m.branch_i[b] * dem::stress_contribution(n, on_i);
    sum[j] += m.branch_j[b] * dem::stress_contribution(n, on_i);
  }
  std::vector<SymTensor> stress(m.spheres());
  for (std::size_t s = 0; s < m.spheres(); ++s) stress[s] = dem::sphere_stress(m, s, sum[s]);
  return stress;
}

}  // namespace

json compare_foreign_result(RunContext& ctx, const std::string& result_file) {
  Scene& scene = ctx.scene;
  json packing_source, rattlers;
  dem::Packing packing = make_packing(scene, &packing_source);
  apply_packing_box(scene, packing);
  validate_run_inputs(scene);
  ForeignResult r = read_foreign(result_file);
  // The result may hold the packing as read or without its rattlers (a demfem run's dem.h5).
  const dem::Packing as_read = packing;
  dem::BondList bonds = bonded_packing(scene, packing, &rattlers);
  if (r.position.size() == as_read.size() && as_read.size() != packing.size()) {
    check_fingerprint(result_file, r, scene, as_read);
    ForeignResult kept = r;
    kept.position.clear(), kept.displacement.clear(), kept.radius.clear(), kept.stress.clear();
    kept.bond_pair.clear(), kept.bond_force.clear(), kept.bond_origin.clear();
    std::vector<char> drop(as_read.size(), 0);
    for (const auto& s : rattlers["spheres"]) drop[s.get<std::size_t>()] = 1;
    std::vector<std::int64_t> new_index(as_read.size(), -1);
    for (std::size_t i = 0; i < as_read.size(); ++i) {
      if (drop[i]) continue;
      new_index[i] = std::int64_t(kept.position.size());
      kept.position.push_back(r.position[i]);
      kept.displacement.push_back(r.displacement[i]);
      kept.radius.push_back(r.radius[i]);
      if (!r.stress.empty()) kept.stress.push_back(r.stress[i]);
    }
    // Bonds inside the dropped pieces go with them.
    for (std::size_t b = 0; b < r.bond_pair.size(); ++b) {
      const std::int64_t i = new_index[std::size_t(r.bond_pair[b][0])],
                         j = new_index[std::size_t(r.bond_pair[b][1])];
      if (i < 0 || j < 0) continue;
      kept.bond_pair.push_back({i, j});
      kept.bond_force.push_back(r.bond_force[b]);
      kept.bond_origin.push_back(r.bond_origin[b]);
    }
    r = std::move(kept);
  }
  check_fingerprint(result_file, r, scene, packing);

  // A model of the same bonds (α areas: the measures read only the geometry), the foreign
  // displacements and stresses as its state, and demfem's measures and dem.h5 from them.
  dem::ModelOptions mo;
  mo.face_tolerance = scene.dem.face_tolerance;
  dem::AreaOptions ao;
  ao.face_tolerance = scene.dem.face_tolerance;
  std::vector<double> areas = dem::bond_areas(packing, bonds, ao);
  const dem::Material material{scene.material.E, scene.material.nu, scene.material.density};
  const dem::UcsModel model =
      dem::make_ucs_model(packing, std::move(bonds), std::move(areas), material, mo, {});
  check_shortening(result_file, r, model, scene.load.strain);
  dem::DemState state = dem::initial_state(model);
  state.u = r.displacement;
  if (!r.stress.empty()) state.stress = r.stress;
  const bool bond_forces = !r.bond_force.empty();
  if (bond_forces) apply_bond_forces(result_file, r, model, state);
  std::string stress_source = r.stress.empty() ? "" : "the result";
  if (r.stress.empty() && bond_forces) {
    std::vector<SymTensor> from_bonds = stresses_from_bond_forces(model, state);
    if (!from_bonds.empty()) {
      state.stress = std::move(from_bonds);
      stress_source = "its bond forces (Eq. 10)";
    }
  }
  const bool stresses = !stress_source.empty();
  dem::MeasureOptions mopt;
  mopt.strain = scene.load.strain;
  mopt.bond_inclination_min_deg = scene.measure.bond_inclination_min_deg;
  mopt.interior_layers = scene.measure.interior_layers;
  mopt.face_tolerance = scene.dem.face_tolerance;
  const dem::UcsMeasurements m = dem::measure_ucs(model, state, mopt);
  dem::write_dem_fields(ctx.out_dir, model, state, m);

  json summary;
  summary["demfem"] = provenance(ctx);
  summary["packing"] = {{"kind", packing.kind}, {"spheres", packing.size()}};
  if (!packing_source.is_null()) summary["packing"]["source"] = packing_source;
  if (!rattlers.is_null()) summary["packing"]["rattlers"] = rattlers;
  json d;
  d["foreign"] = {{"file", result_file},
                  {"code", r.code},
                  {"stresses", stresses},
                  {"stress_source", stresses ? json(stress_source) : json(nullptr)},
                  {"bond_forces", bond_forces}};
  d["stable"] = true;
  d["spheres"] = packing.size();
  d["bonds"] = model.bonds.size();
  const double nu = scene.material.nu, E = scene.material.E;
  json undefined = json::object();
  if (std::isfinite(r.reaction)) {
    const double E_macro = dem::macro_young_modulus(
        r.reaction, packing.box.size.x * packing.box.size.y, scene.load.strain);
    d["E_macro"] = E_macro;
    d["E_error"] = relative_error(E_macro, E);
  } else {
    d["E_macro"] = d["E_error"] = nullptr;
    undefined["E"] = "the foreign result has no reaction attribute";
  }
  d["nu_diagonal"] = finite_or_null(m.nu_diagonal);
  d["nu_diagonal_error"] = finite_or_null(relative_error(m.nu_diagonal, nu));
  d["nu_bonds"] = m.inclined_bonds > 0 ? finite_or_null(m.nu_bonds) : json(nullptr);
  d["nu_bonds_error"] =
      m.inclined_bonds > 0 ? finite_or_null(relative_error(m.nu_bonds, nu)) : json(nullptr);
  d["nu_faces"] = finite_or_null(m.nu_faces);
  d["nu_faces_error"] = finite_or_null(relative_error(m.nu_faces, nu));
  d["nu_interior"] = finite_or_null(m.nu_interior);
  d["nu_interior_error"] = finite_or_null(relative_error(m.nu_interior, nu));
  // E_interior needs the platen stress: from the reaction, over the interior's own strain.
  const double E_interior =
      std::isfinite(r.reaction) && m.interior_strain_zz != 0
          ? r.reaction / (packing.box.size.x * packing.box.size.y) / m.interior_strain_zz
          : std::nan("");
  d["E_interior"] = finite_or_null(E_interior);
  d["E_interior_error"] = finite_or_null(relative_error(E_interior, E));
  d["interior_spheres"] = m.interior_spheres;
  for (const auto& [key, why] : m.undefined) undefined[key] = why;
  if (!std::isfinite(E_interior) && !undefined.contains("E_interior"))
    undefined["E_interior"] = "the foreign result has no reaction attribute";
  if (!stresses)
    undefined["stress"] = bond_forces ? "the foreign result has no sphere stresses, and its bond "
                                        "forces leave out the platens' wall bonds"
                                      : "the foreign result has neither sphere stresses nor bond "
                                        "forces";
  d["undefined"] = undefined;
  summary["dem"] = d;
  summary["fem"] = run_fem_stage(ctx, packing);
  summary["compare"] = run_compare_stage(ctx.out_dir, scene, summary);
  if (!stresses)
    for (const char* key : {"stress_error_l2", "stress_error_l2_interior", "stress_zz_mean_error"})
      summary["compare"][key] = nullptr;
  return summary;
}

}  // namespace demfem
