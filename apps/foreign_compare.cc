#include "apps/foreign_compare.h"

#include <cmath>
#include <sstream>

#include "common/errors.h"
#include "common/h5file.h"
#include "dem/area_models.h"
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

ForeignResult read_foreign(const std::string& path) {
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
  } catch (const h5::Error& e) {
    throw FileError(e.what());
  }
  for (std::size_t i = 0; i < r.position.size(); ++i)
    for (int k = 0; k < 3; ++k)
      if (!std::isfinite(r.position[i][k]) || !std::isfinite(r.displacement[i][k]))
        throw FileError(path + ": sphere " + std::to_string(i) + " has a non-finite value");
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

json finite_or_null(double x) {
  return std::isfinite(x) ? json(x) : json(nullptr);
}

double relative_error(double measured, double expected) {
  return expected != 0 ? measured / expected - 1.0 : measured - expected;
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
    std::vector<char> drop(as_read.size(), 0);
    for (const auto& s : rattlers["spheres"]) drop[s.get<std::size_t>()] = 1;
    for (std::size_t i = 0; i < as_read.size(); ++i) {
      if (drop[i]) continue;
      kept.position.push_back(r.position[i]);
      kept.displacement.push_back(r.displacement[i]);
      kept.radius.push_back(r.radius[i]);
      if (!r.stress.empty()) kept.stress.push_back(r.stress[i]);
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
  d["foreign"] = {{"file", result_file}, {"code", r.code}, {"stresses", !r.stress.empty()}};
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
  if (r.stress.empty()) undefined["stress"] = "the foreign result has no /spheres/stress";
  d["undefined"] = undefined;
  summary["dem"] = d;
  summary["fem"] = run_fem_stage(ctx, packing);
  summary["compare"] = run_compare_stage(ctx.out_dir, scene, summary);
  if (r.stress.empty())
    for (const char* key : {"stress_error_l2", "stress_error_l2_interior", "stress_zz_mean_error"})
      summary["compare"][key] = nullptr;
  return summary;
}

}  // namespace demfem
