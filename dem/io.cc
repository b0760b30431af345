#include "dem/io.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <memory>
#include <numeric>
#include <sstream>

#include "common/atomic_file.h"
#include "common/errors.h"
#include "common/h5file.h"

namespace demfem::dem {
namespace {

using u64 = std::uint64_t;

std::vector<double> flatten(const std::vector<SymTensor>& v) {
  std::vector<double> out;
  out.reserve(9 * v.size());
  for (const SymTensor& s : v) {
    const double row[9] = {s.xx, s.xy, s.xz, s.xy, s.yy, s.yz, s.xz, s.yz, s.zz};
    out.insert(out.end(), row, row + 9);
  }
  return out;
}

}  // namespace

void write_packing(const std::string& path, const Packing& packing) {
  AtomicPath target(path);
  {
    h5::File f(target.temporary(), h5::File::Mode::create_truncate);
    f.write("/spheres/position", flatten(packing.position), {u64(packing.size()), 3});
    f.write("/spheres/radius", packing.radius, {u64(packing.size())});
    f.write_attribute(
        "/", "box",
        std::vector<double>{packing.box.size.x, packing.box.size.y, packing.box.size.z});
    f.write_attribute("/", "kind", packing.kind);
    // Marks the file as this tool's: `demfem packing --out` replaces no other file.
    f.write_attribute("/", "tool", std::string("demfem"));
    f.write_attribute("/", "format", std::vector<double>{1});
    f.write_attribute("/", "seed", std::vector<double>{double(packing.seed)});
  }
  target.commit();
}

namespace {
// Enough digits to tell a value just outside the box from the box side (float32 coordinates).
std::string exact(double v) {
  std::ostringstream s;
  s.precision(17);
  s << v;
  return s.str();
}
}  // namespace

Packing read_packing(const std::string& path) {
  Packing p;
  try {
    h5::File f(path, h5::File::Mode::read);
    const auto box = f.read_attribute_doubles("/", "box");
    if (box.size() != 3) throw FileError(path + ": attribute box must have 3 values");
    p.box.size = {box[0], box[1], box[2]};
    for (int k = 0; k < 3; ++k)
      if (!(box[k] > 0) || !std::isfinite(box[k]))
        throw FileError(path + ": box side " + std::to_string(k) + " must be > 0");
      else if (!(box[k] >= 1e-100 && box[k] <= 1e100))  // volumes must stay normal doubles
        throw FileError(path + ": box side " + std::to_string(k) + " is " + exact(box[k]) +
                        ": must lie in [1e-100, 1e100] m");
    const auto shape = f.shape("/spheres/position");
    if (shape.size() != 2 || shape[1] != 3)
      throw FileError(path + ": /spheres/position must have shape (N, 3)");
    const auto xyz = f.read_doubles("/spheres/position");
    p.radius = f.read_doubles("/spheres/radius");
    if (p.radius.size() != shape[0])
      throw FileError(path + ": /spheres/radius has " + std::to_string(p.radius.size()) +
                      " values for " + std::to_string(shape[0]) + " positions");
    p.kind = f.has_attribute("/", "kind") ? f.read_attribute_string("/", "kind") : "file";
    if (f.has_attribute("/", "seed")) {
      const auto seed = f.read_attribute_doubles("/", "seed");
      // A seed is a non-negative integer below 2^64; anything else would be undefined to cast.
      if (seed.size() != 1 || !(seed[0] >= 0) || !(seed[0] < 18446744073709551616.0) ||
          seed[0] != std::floor(seed[0]))
        throw FileError(path + ": attribute seed must be one non-negative integer");
      p.seed = u64(seed[0]);
    }
    p.position = unflatten_vectors(xyz);
  } catch (const h5::Error& e) {
    throw FileError(e.what());
  }
  if (p.size() == 0) throw FileError(path + ": packing has no spheres");
  for (std::size_t s = 0; s < p.size(); ++s) {
    const Vec3 x = p.position[s];
    if (!std::isfinite(x.x) || !std::isfinite(x.y) || !std::isfinite(x.z))
      throw FileError(path + ": sphere " + std::to_string(s) + " has a non-finite position");
    const double box_max = std::max({p.box.size.x, p.box.size.y, p.box.size.z});
    if (!(p.radius[s] > 0) || !std::isfinite(p.radius[s]))
      throw FileError(path + ": sphere " + std::to_string(s) + " has radius " + exact(p.radius[s]) +
                      " (must be > 0)");
    if (p.radius[s] > box_max)
      throw FileError(path + ": sphere " + std::to_string(s) + " has radius " + exact(p.radius[s]) +
                      ", larger than the box (" + exact(box_max) + ")");
    if (p.radius[s] < 1e-12 * box_max)
      throw FileError(path + ": sphere " + std::to_string(s) + " has radius " + exact(p.radius[s]) +
                      ", below 1e-12 of the box (" + exact(box_max) + ")");
    const double slack = 1e-9 * box_max;
    for (int k = 0; k < 3; ++k)
      if (x[k] < -slack || x[k] > p.box.size[k] + slack) {
        std::ostringstream msg;
        msg << path << ": sphere " << s << " centre (" << exact(x.x) << ", " << exact(x.y) << ", "
            << exact(x.z) << ") lies outside the box (" << exact(p.box.size.x) << ", "
            << exact(p.box.size.y) << ", " << exact(p.box.size.z) << ")";
        throw FileError(msg.str());
      }
  }
  // Duplicate centres make a zero-length bond.
  std::vector<std::size_t> order(p.size());
  std::iota(order.begin(), order.end(), 0);
  auto less = [&](std::size_t a, std::size_t b) {
    const Vec3 &x = p.position[a], &y = p.position[b];
    return std::tie(x.x, x.y, x.z) < std::tie(y.x, y.y, y.z);
  };
  std::sort(order.begin(), order.end(), less);
  for (std::size_t k = 1; k < order.size(); ++k) {
    const Vec3 d = p.position[order[k]] - p.position[order[k - 1]];
    if (norm(d) <= 1e-12 * p.radius[order[k]])
      throw FileError(path + ": spheres " + std::to_string(order[k - 1]) + " and " +
                      std::to_string(order[k]) + " have the same centre");
  }
  return p;
}

namespace {

// Rank 0's string on every rank of `comm`.
std::string broadcast(const std::string& text, const h5::Parallel& p) {
  long size = long(text.size());
  MPI_Bcast(&size, 1, MPI_LONG, 0, p.comm);
  std::string out = text;
  out.resize(std::size_t(size));
  MPI_Bcast(out.data(), int(size), MPI_CHAR, 0, p.comm);
  return out;
}

}  // namespace

void write_dem_fields(const std::string& directory, const UcsModel& model, const DemState& state,
                      const UcsMeasurements& measurements, const h5::Parallel* parallel) {
  const std::size_t ns = model.spheres(), nb = model.bonds.size();
  const std::string h5_name = "dem.h5";
  const bool writes_alone = !parallel || parallel->rank == 0;
  {
    // Rank 0 names the temporary file and renames it into place once every rank has closed it.
    std::unique_ptr<AtomicPath> target;
    if (writes_alone) target = std::make_unique<AtomicPath>(directory + "/" + h5_name);
    const std::string temporary =
        parallel ? broadcast(target ? target->temporary() : std::string(), *parallel)
                 : target->temporary();
    {
      h5::File f = parallel ? h5::File(temporary, *parallel)
                            : h5::File(temporary, h5::File::Mode::create_truncate);
      f.write("/spheres/position", flatten(model.packing.position), {u64(ns), 3});
      f.write("/spheres/radius", model.packing.radius, {u64(ns)});
      f.write("/spheres/displacement", flatten(state.u), {u64(ns), 3});
      f.write("/spheres/stress", flatten(state.stress), {u64(ns), 9});
      f.write("/spheres/nu", measurements.nu_per_sphere, {u64(ns)});
      f.write("/spheres/volume", model.volume, {u64(ns)});
      std::vector<double> coordination(model.coordination.begin(), model.coordination.end());
      f.write("/spheres/coordination", coordination, {u64(ns)});
      std::vector<double> platen(model.platen.begin(), model.platen.end());
      f.write("/spheres/platen", platen, {u64(ns)});
      std::vector<std::int64_t> pairs(2 * nb);
      for (std::size_t b = 0; b < nb; ++b) {
        pairs[2 * b] = model.bonds.i[b];
        pairs[2 * b + 1] = model.bonds.j[b];
      }
      f.write("/bonds/pairs", pairs, {u64(nb), 2});
      std::vector<std::int64_t> index(ns);
      std::iota(index.begin(), index.end(), std::int64_t{0});
      f.write("/spheres/index", index, {u64(ns)});  // Polyvertex connectivity for XDMF readers
      f.write("/bonds/area", model.area, {u64(nb)});
      f.write("/bonds/initial_length", model.bonds.initial_length, {u64(nb)});
      f.write("/bonds/normal_force", state.normal_force, {u64(nb)});
      f.write("/bonds/tangential_force", flatten(state.tangential_force), {u64(nb), 3});
      f.write("/bonds/nu", measurements.nu_per_bond, {u64(nb)});
      std::vector<double> inclined(measurements.bond_inclined.begin(),
                                   measurements.bond_inclined.end());
      f.write("/bonds/inclined", inclined, {u64(nb)});
      if (const std::size_t nw = model.wall_bonds.size(); nw > 0) {
        std::vector<std::int64_t> sphere(nw), side(nw);
        std::vector<double> area(nw), gap(nw);
        for (std::size_t k = 0; k < nw; ++k) {
          const WallBond& w = model.wall_bonds[k];
          sphere[k] = w.sphere;
          side[k] = w.side;
          area[k] = w.area;
          gap[k] = w.gap;
        }
        f.write("/wall_bonds/sphere", sphere, {u64(nw)});
        f.write("/wall_bonds/side", side, {u64(nw)});
        f.write("/wall_bonds/area", area, {u64(nw)});
        f.write("/wall_bonds/gap", gap, {u64(nw)});
        f.write("/wall_bonds/normal_force", state.wall_normal_force, {u64(nw)});
      }
      f.write_attribute("/", "box",
                        std::vector<double>{model.packing.box.size.x, model.packing.box.size.y,
                                            model.packing.box.size.z});
    }
    if (parallel) MPI_Barrier(parallel->comm);
    if (target) target->commit();
  }
  if (!writes_alone) return;  // the XDMF files are rank 0's
  // XDMF: spheres as a Polyvertex grid, bonds as a Polyline grid over the same points.
  auto item = [&](const std::string& dataset, std::size_t rows, int cols) {
    std::ostringstream s;
    s << "<DataItem Dimensions=\"" << rows;
    if (cols > 1) s << " " << cols;
    s << "\" NumberType=\""
      << (dataset == "/bonds/pairs" || dataset == "/spheres/index" ? "Int\" Precision=\"8"
                                                                   : "Float\" Precision=\"8")
      << "\" Format=\"HDF\">" << h5_name << ":" << dataset << "</DataItem>";
    return s.str();
  };
  std::ostringstream x;
  x << "<?xml version=\"1.0\" ?>\n<Xdmf Version=\"3.0\">\n <Domain>\n";
  x << "  <Grid Name=\"spheres\" GridType=\"Uniform\">\n";
  x << "   <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" << ns
    << "\" NodesPerElement=\"1\">" << item("/spheres/index", ns, 1) << "</Topology>\n";
  x << "   <Geometry GeometryType=\"XYZ\">" << item("/spheres/position", ns, 3) << "</Geometry>\n";
  const std::pair<const char*, int> fields[] = {
      {"radius", 1}, {"displacement", 3}, {"stress", 9}, {"nu", 1},
      {"volume", 1}, {"coordination", 1}, {"platen", 1}};
  for (const auto& [name, cols] : fields) {
    const char* type = cols == 1 ? "Scalar" : (cols == 3 ? "Vector" : "Tensor");
    x << "   <Attribute Name=\"" << name << "\" AttributeType=\"" << type << "\" Center=\"Node\">"
      << item(std::string("/spheres/") + name, ns, cols) << "</Attribute>\n";
  }
  x << "  </Grid>\n </Domain>\n</Xdmf>\n";
  write_file_atomically(directory + "/dem.xdmf", x.str());
  // Bonds in a file of their own: several readers (meshio) take one grid per file.
  x.str("");
  x << "<?xml version=\"1.0\" ?>\n<Xdmf Version=\"3.0\">\n <Domain>\n";
  x << "  <Grid Name=\"bonds\" GridType=\"Uniform\">\n";
  x << "   <Topology TopologyType=\"Polyline\" NumberOfElements=\"" << nb
    << "\" NodesPerElement=\"2\">" << item("/bonds/pairs", nb, 2) << "</Topology>\n";
  x << "   <Geometry GeometryType=\"XYZ\">" << item("/spheres/position", ns, 3) << "</Geometry>\n";
  x << "   <Attribute Name=\"displacement\" AttributeType=\"Vector\" Center=\"Node\">"
    << item("/spheres/displacement", ns, 3) << "</Attribute>\n";
  const std::pair<const char*, int> bond_fields[] = {
      {"area", 1}, {"normal_force", 1}, {"tangential_force", 3}, {"nu", 1}, {"inclined", 1}};
  for (const auto& [name, cols] : bond_fields) {
    x << "   <Attribute Name=\"" << name << "\" AttributeType=\""
      << (cols == 1 ? "Scalar" : "Vector") << "\" Center=\"Cell\">"
      << item(std::string("/bonds/") + name, nb, cols) << "</Attribute>\n";
  }
  x << "  </Grid>\n </Domain>\n</Xdmf>\n";
  write_file_atomically(directory + "/dem_bonds.xdmf", x.str());
}

}  // namespace demfem::dem
