#include "compare/power_diagram.h"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Hidden_point_memory_policy.h>
#include <CGAL/Regular_triangulation_3.h>
#include <CGAL/Regular_triangulation_cell_base_3.h>
#include <CGAL/Regular_triangulation_vertex_base_3.h>
#include <CGAL/Triangulation_cell_base_with_info_3.h>
#include <CGAL/Triangulation_vertex_base_with_info_3.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iterator>
#include <sstream>
#include <stdexcept>
#include <utility>

namespace demfem::compare {
namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
// Vertex info: point id, < N for a real sphere, >= N for a mirror (see Mirrors).
using Vb =
    CGAL::Triangulation_vertex_base_with_info_3<std::int64_t, K,
                                                CGAL::Regular_triangulation_vertex_base_3<K>>;
using P = std::array<double, 3>;
// Cell info: the cell's weighted circumcentre (a power-diagram vertex), computed once and kept
// in the cell so that circulating around an edge touches no other memory, and the last sphere
// whose incident cells were visited (a stamp that never needs clearing). Hidden points are not
// kept in the cells: we find hidden spheres by their missing vertex, which is cheaper.
struct CellInfo {
  P centre{};
  std::int64_t stamp = -1;
};
using Cb = CGAL::Triangulation_cell_base_with_info_3<
    CellInfo, K,
    CGAL::Regular_triangulation_cell_base_3<K, CGAL::Triangulation_cell_base_3<K>,
                                            CGAL::Discard_hidden_points>>;
using Tds = CGAL::Triangulation_data_structure_3<Vb, Cb, CGAL::Sequential_tag>;
using Rt = CGAL::Regular_triangulation_3<K, Tds>;
using WPoint = K::Weighted_point_3;
using BPoint = K::Point_3;

inline P sub(const P& a, const P& b) {
  return {a[0] - b[0], a[1] - b[1], a[2] - b[2]};
}
inline double dot(const P& a, const P& b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}
inline P cross(const P& a, const P& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}

// Box planes k = 0..5 are x=0, x=Lx, y=0, y=Ly, z=0, z=Lz; axis k/2, high side k%2.
inline double inside_distance(const P& q, int k, const P& box) {
  const int a = k >> 1;
  return (k & 1) ? box[a] - q[a] : q[a];
}

// Sutherland-Hodgman clip of a convex polygon by the half-space dist(q) >= 0. Vertices within
// `eps` outside are kept as they are: a face lying on the plane (a wall) must survive round-off.
template <class Dist>
void clip(std::vector<P>& poly, std::vector<P>& scratch, double eps, Dist dist) {
  scratch.clear();
  const std::size_t n = poly.size();
  for (std::size_t m = 0; m < n; ++m) {
    const P& a = poly[m];
    const P& b = poly[(m + 1) % n];
    const double da = dist(a), db = dist(b);
    const bool ain = da >= -eps, bin = db >= -eps;
    if (ain) scratch.push_back(a);
    if (ain != bin) {
      const double t = std::clamp(da / (da - db), 0.0, 1.0);
      scratch.push_back(
          {a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), a[2] + t * (b[2] - a[2])});
    }
  }
  poly.swap(scratch);
}

// Twice the vector area of a polygon (any orientation).
P vector_area2(const std::vector<P>& poly) {
  P s{0, 0, 0};
  for (std::size_t m = 1; m + 1 < poly.size(); ++m) {
    const P c = cross(sub(poly[m], poly[0]), sub(poly[m + 1], poly[0]));
    s = {s[0] + c[0], s[1] + c[1], s[2] + c[2]};
  }
  return s;
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// If every centre and every box side is, to 1e-12 relative, an integer multiple (below 2^20) of
// one step g, returns g; otherwise 0. The step is the smallest gap between distinct coordinates.
double lattice_step(const std::vector<std::array<double, 3>>& centres,
                    const std::array<double, 3>& box) {
  double g = 0;
  std::vector<double> x(centres.size());
  for (int a = 0; a < 3; ++a) {
    for (std::size_t i = 0; i < centres.size(); ++i) x[i] = centres[i][a];
    std::sort(x.begin(), x.end());
    for (std::size_t i = 1; i < x.size(); ++i) {
      const double gap = x[i] - x[i - 1];
      if (gap > 1e-9 * box[a] && (g == 0 || gap < g)) g = gap;
    }
  }
  if (!(g > 0)) return 0;
  auto on_grid = [g](double c) {
    const double m = std::round(c / g);
    return m >= 0 && m < double(1 << 20) && std::abs(c - m * g) <= 1e-12 * g;
  };
  for (int a = 0; a < 3; ++a)
    if (!on_grid(box[a])) return 0;
  for (const auto& c : centres)
    for (int a = 0; a < 3; ++a)
      if (!on_grid(c[a])) return 0;
  return g;
}

PowerDiagram compute_unscaled(const std::vector<std::array<double, 3>>& centres,
                              const std::vector<double>& radii, std::array<double, 3> box,
                              double zero_face_tolerance) {
  const auto t_start = std::chrono::steady_clock::now();
  const std::int64_t n = static_cast<std::int64_t>(centres.size());
  if (radii.size() != centres.size())
    throw std::invalid_argument("compute_power_diagram: " + std::to_string(centres.size()) +
                                " centres but " + std::to_string(radii.size()) + " radii");
  if (n == 0) throw std::invalid_argument("compute_power_diagram: no spheres");
  for (int a = 0; a < 3; ++a)
    if (!(box[a] > 0) || !std::isfinite(box[a]))
      throw std::invalid_argument("compute_power_diagram: box sides must be positive");
  const double box_volume = box[0] * box[1] * box[2];
  const double box_surface = 2 * (box[0] * box[1] + box[1] * box[2] + box[0] * box[2]);
  const double lmax = std::max({box[0], box[1], box[2]});
  const double spacing = std::cbrt(box_volume / double(n));  // typical centre distance
  // A centre closer than this to a face counts as on it: it is not mirrored (its mirror would
  // coincide with it) and its cell is cut by the plane instead.
  const double on_plane = 1e-9 * spacing;
  // Clipping tolerance: round-off of the weighted circumcentres is ~1e-16 L; a cell vertex
  // within this distance outside a plane is on it.
  const double eps = 1e-12 * lmax;
  for (std::int64_t i = 0; i < n; ++i) {
    if (!(radii[i] > 0) || !std::isfinite(radii[i]))
      throw std::invalid_argument("compute_power_diagram: radius of sphere " + std::to_string(i) +
                                  " is not positive");
    for (int a = 0; a < 3; ++a)
      if (!(centres[i][a] >= -on_plane && centres[i][a] <= box[a] + on_plane))
        throw std::invalid_argument("compute_power_diagram: centre of sphere " + std::to_string(i) +
                                    " lies outside the box");
  }

  PowerDiagram d;
  d.box = box;
  std::ostringstream diag;

  // ---- Build: real spheres plus mirrors. A mirror (reflection across one, two or three box
  // planes, same weight) never beats its original inside the box, so any set of mirrors leaves
  // the cells of the real spheres inside the box unchanged; mirrors only make the cells near the
  // walls bounded and small. Mirrors are added in bands of growing depth until no real sphere
  // is on the convex hull (unbounded cell).
  const auto t_build = std::chrono::steady_clock::now();
  // Power diagrams do not change when every weight drops by the same amount. With equal radii
  // (lattices) all weights become exactly 0, which shortens the exact-arithmetic fallback that
  // CGAL takes on the lattices' many cospherical (degenerate) power tests.
  const bool equal_radii =
      std::all_of(radii.begin(), radii.end(), [&](double r) { return r == radii[0]; });
  const double weight_shift = equal_radii ? radii[0] * radii[0] : 0.0;
  auto weight = [&](std::int64_t i) { return radii[i] * radii[i] - weight_shift; };
  Rt rt;
  std::vector<std::int64_t> mirror_src;       // original sphere of mirror id N + m
  std::vector<unsigned char> mirror_mask;     // planes it is reflected across (bit k)
  std::vector<std::uint64_t> inserted(n, 0);  // per sphere: bit `mask` set once inserted
  std::vector<unsigned char> own_wall(n, 0);  // planes across which the sphere has a mirror
  std::vector<std::pair<WPoint, std::int64_t>> batch;
  batch.reserve(std::size_t(n) + std::size_t(n) / 4);
  for (std::int64_t i = 0; i < n; ++i)
    batch.emplace_back(WPoint(BPoint(centres[i][0], centres[i][1], centres[i][2]), weight(i)), i);
  double depth = spacing;
  bool bounded = false;
  for (int round = 0; round < 8 && !bounded; ++round, depth *= 2) {
    for (std::int64_t i = 0; i < n; ++i) {
      // Per axis, the planes this centre is near: a reflection combines at most one per axis.
      int options[3][3];
      int count[3];
      for (int a = 0; a < 3; ++a) {
        count[a] = 0;
        options[a][count[a]++] = -1;
        for (int side = 0; side < 2; ++side) {
          const double dist = side ? box[a] - centres[i][a] : centres[i][a];
          if (dist > on_plane && dist < depth) options[a][count[a]++] = 2 * a + side;
        }
      }
      for (int ox = 0; ox < count[0]; ++ox)
        for (int oy = 0; oy < count[1]; ++oy)
          for (int oz = 0; oz < count[2]; ++oz) {
            unsigned mask = 0;
            const int ks[3] = {options[0][ox], options[1][oy], options[2][oz]};
            P q = centres[i];
            for (int a = 0; a < 3; ++a) {
              if (ks[a] < 0) continue;
              mask |= 1u << ks[a];
              q[a] = (ks[a] & 1) ? box[a] + (box[a] - q[a]) : -q[a];
            }
            if (mask == 0 || (inserted[i] >> mask) & 1u) continue;
            inserted[i] |= std::uint64_t(1) << mask;
            if ((mask & (mask - 1)) == 0) own_wall[i] |= static_cast<unsigned char>(mask);
            batch.emplace_back(WPoint(BPoint(q[0], q[1], q[2]), weight(i)),
                               n + std::int64_t(mirror_src.size()));
            mirror_src.push_back(i);
            mirror_mask.push_back(static_cast<unsigned char>(mask));
          }
    }
    rt.insert(batch.begin(), batch.end());  // spatially sorted, sequential (see docs/areas.md)
    batch.clear();
    std::vector<Rt::Vertex_handle> hull;
    rt.adjacent_vertices(rt.infinite_vertex(), std::back_inserter(hull));
    bounded =
        std::none_of(hull.begin(), hull.end(), [&](Rt::Vertex_handle v) { return v->info() < n; });
  }
  d.mirror_count = static_cast<std::int64_t>(mirror_src.size());
  if (!bounded) {
    diag << "some real spheres still have unbounded cells after " << d.mirror_count << " mirrors; ";
    d.invariants_ok = false;
  }
#ifndef NDEBUG
  // CGAL's own combinatorial and power-test validation. It re-runs every degenerate power test
  // in exact arithmetic and costs more than the build on lattices, so Release builds rely on
  // the volume and wall-area invariants below, which any broken cell would violate.
  if (!rt.is_valid(false)) {
    diag << "CGAL reports an invalid regular triangulation; ";
    d.invariants_ok = false;
  }
#endif

  std::vector<Rt::Vertex_handle> vertex(n);
  for (auto v = rt.finite_vertices_begin(); v != rt.finite_vertices_end(); ++v)
    if (v->info() < n) vertex[v->info()] = v;
  d.hidden.assign(n, 0);
  for (std::int64_t i = 0; i < n; ++i)
    if (vertex[i] == Rt::Vertex_handle()) {
      d.hidden[i] = 1;
      ++d.hidden_count;
    }
  d.build_seconds = seconds_since(t_build);

  // ---- Areas. Every cell vertex is a weighted circumcentre: compute each once.
  const auto t_area = std::chrono::steady_clock::now();
  // Per sphere and plane, the most negative inside-distance of any cell vertex: a cell that
  // reaches beyond a plane without a mirror across it is cut there and needs a cap (wall).
  std::vector<std::array<double, 6>> reach(n);
  for (auto& r : reach) r.fill(0.0);
  for (auto c = rt.finite_cells_begin(); c != rt.finite_cells_end(); ++c) {
    const BPoint q = rt.dual(c);
    c->info() = {{q.x(), q.y(), q.z()}, -1};
    double lowest[6];
    for (int k = 0; k < 6; ++k)
      lowest[k] = std::min(0.0, inside_distance(c->info().centre, k, box));
    for (int m = 0; m < 4; ++m) {
      const std::int64_t g = c->vertex(m)->info();
      if (g >= n) continue;
      for (int k = 0; k < 6; ++k) reach[g][k] = std::min(reach[g][k], lowest[k]);
    }
  }

  std::vector<char> needs_clip(n, 0);
  for (std::int64_t i = 0; i < n; ++i)
    for (int k = 0; k < 6; ++k) needs_clip[i] |= reach[i][k] < -eps;

  d.cell_volume.assign(n, 0.0);
  d.wall_area.assign(n, 0.0);
  d.wall_area_by_plane.assign(n, std::array<double, 6>{});
  d.face_area.assign(n, 0.0);
  d.face_count.assign(n, 0);
  std::int64_t unbounded_faces = 0;
  std::vector<P> poly, scratch;
  poly.reserve(64);
  scratch.reserve(64);

  // One face per Delaunay edge with a real end: `ga` real, `other` real (gb > ga) or a mirror.
  auto process_edge = [&](const Rt::Edge& e, std::int64_t ga, Rt::Vertex_handle other) {
    const std::int64_t gb = other->info();
    const bool b_real = gb < n;
    int wall_plane = -1;  // the face between a sphere and its own single-plane mirror
    if (!b_real) {
      const unsigned char m = mirror_mask[gb - n];
      // A foreign mirror never beats its original inside the box, so its face with a real
      // sphere has no area there: skip it (the volume invariant would show if it had).
      if (mirror_src[gb - n] != ga || (m & (m - 1)) != 0) return;
      wall_plane = 0;
      while (!((m >> wall_plane) & 1)) ++wall_plane;
    }
    poly.clear();
    bool finite = true;
    auto cc = rt.incident_cells(e), done = cc;
    do {
      if (rt.is_infinite(cc)) {
        finite = false;
        break;
      }
      poly.push_back(cc->info().centre);
    } while (++cc != done);
    if (!finite) {
      ++unbounded_faces;
      return;
    }
    // The face's vertices are vertices of ga's cell: if that cell stays inside the box (the
    // common case), so does the face and there is nothing to clip.
    if (needs_clip[ga]) {
      double lowest[6] = {0, 0, 0, 0, 0, 0};
      for (const P& q : poly)
        for (int k = 0; k < 6; ++k) lowest[k] = std::min(lowest[k], inside_distance(q, k, box));
      for (int k = 0; k < 6; ++k)
        if (k != wall_plane && lowest[k] < -eps)
          clip(poly, scratch, eps, [&](const P& q) { return inside_distance(q, k, box); });
    }
    if (poly.size() < 3) {
      if (b_real) ++d.dropped_faces;
      return;
    }
    // Face plane: the power bisector, from the input (not from the rounded circumcentres).
    const P& ca = centres[ga];
    const P cb{other->point().x(), other->point().y(), other->point().z()};
    const double wa = weight(ga);
    const double wb = other->point().weight();
    const P ab = sub(cb, ca);
    const double len = std::sqrt(dot(ab, ab));
    const P unit{ab[0] / len, ab[1] / len, ab[2] / len};
    const double area = 0.5 * std::abs(dot(vector_area2(poly), unit));
    // Signed distances from the centres to the bisector (a power cell need not hold its centre).
    const double ha = (len * len + wa - wb) / (2 * len);
    d.cell_volume[ga] += area * ha / 3;
    if (b_real) {
      d.cell_volume[gb] += area * (len - ha) / 3;
      if (area > zero_face_tolerance * radii[ga] * radii[gb]) {
        d.faces.push_back({std::min(ga, gb), std::max(ga, gb), area});
        d.face_area[ga] += area;
        d.face_area[gb] += area;
        ++d.face_count[ga];
        ++d.face_count[gb];
      } else {
        ++d.dropped_faces;
      }
    } else {
      d.wall_area[ga] += area;
      d.wall_area_by_plane[ga][wall_plane] += area;
    }
  };

  // Edges enumerated from each real vertex (stamping the neighbours seen): cheaper than CGAL's
  // Edge_iterator, which circulates around every edge of every cell to find its canonical cell,
  // and than CGAL's incident_cells, which sets and then clears a flag in every cell it visits.
  std::vector<std::int64_t> stamp(std::size_t(n) + mirror_src.size(), -1);
  std::vector<Rt::Cell_handle> around;
  // Vertices in container order, which is CGAL's spatially sorted insertion order: neighbouring
  // spheres' cells are then close in memory, whatever the order of the input.
  for (auto v = rt.finite_vertices_begin(); v != rt.finite_vertices_end(); ++v) {
    const std::int64_t i = v->info();
    if (i >= n) continue;
    around.clear();
    around.push_back(v->cell());
    v->cell()->info().stamp = i;
    for (std::size_t next = 0; next < around.size(); ++next) {
      const Rt::Cell_handle c = around[next];
      const int iv = c->index(v);
      for (int k = 0; k < 4; ++k) {
        if (k == iv) continue;
        const Rt::Cell_handle nb = c->neighbor(k);  // shares the facet opposite k, so holds v
        if (nb->info().stamp == i) continue;
        nb->info().stamp = i;
        around.push_back(nb);
      }
      for (int k = 0; k < 4; ++k) {
        if (k == iv) continue;
        const Rt::Vertex_handle w = c->vertex(k);
        if (rt.is_infinite(w)) continue;  // an unbounded cell: reported by process_edge
        const std::int64_t g = w->info();
        if (stamp[g] == i) continue;
        stamp[g] = i;
        if (g < i) continue;  // a real neighbour already done this face
        process_edge(Rt::Edge(c, iv, k), i, w);
      }
    }
  }

  // ---- Caps: a cell cut by a plane (its centre on the face, or no mirror far enough) gets the
  // wall polygon by clipping the box face rectangle with the cell's bisector half-spaces.
  std::vector<Rt::Vertex_handle> neighbours;
  for (std::int64_t i = 0; i < n; ++i) {
    if (d.hidden[i]) continue;
    bool cut = false;
    for (int k = 0; k < 6; ++k) {
      if (reach[i][k] >= -eps) continue;
      if ((own_wall[i] >> k) & 1) {
        diag << "sphere " << i << " reaches beyond plane " << k << " despite its mirror; ";
        d.invariants_ok = false;
        continue;
      }
      if (!cut) {
        neighbours.clear();
        rt.finite_adjacent_vertices(vertex[i], std::back_inserter(neighbours));
        cut = true;
      }
      const int a = k >> 1, b = (a + 1) % 3, c = (a + 2) % 3;
      const double at = (k & 1) ? box[a] : 0.0;
      poly.clear();
      const double corners[4][2] = {{0, 0}, {box[b], 0}, {box[b], box[c]}, {0, box[c]}};
      for (const auto& uv : corners) {
        P q;
        q[a] = at;
        q[b] = uv[0];
        q[c] = uv[1];
        poly.push_back(q);
      }
      const P& ci = centres[i];
      const double wi = weight(i);
      for (const Rt::Vertex_handle& v : neighbours) {
        const P cj{v->point().x(), v->point().y(), v->point().z()};
        const double wj = v->point().weight();
        const P ij = sub(cj, ci);
        const double len = std::sqrt(dot(ij, ij));
        const P unit{ij[0] / len, ij[1] / len, ij[2] / len};
        const double hi = (len * len + wi - wj) / (2 * len);
        clip(poly, scratch, eps, [&](const P& q) { return hi - dot(unit, sub(q, ci)); });
        if (poly.size() < 3) break;
      }
      if (poly.size() < 3) continue;
      const double area = 0.5 * std::abs(vector_area2(poly)[a]);
      d.wall_area[i] += area;
      d.wall_area_by_plane[i][k] += area;
      d.cell_volume[i] += area * inside_distance(ci, k, box) / 3;
    }
    if (cut) ++d.cut_cells;
  }
  std::sort(d.faces.begin(), d.faces.end(), [](const PowerFace& x, const PowerFace& y) {
    return x.i != y.i ? x.i < y.i : x.j < y.j;
  });
  d.area_seconds = seconds_since(t_area);

  if (unbounded_faces > 0) {
    diag << unbounded_faces << " faces of real spheres are unbounded; ";
    d.invariants_ok = false;
  }
  double sum_v = 0, sum_w = 0;
  for (std::int64_t i = 0; i < n; ++i) {
    sum_v += d.cell_volume[i];
    sum_w += d.wall_area[i];
  }
  d.volume_error = std::abs(sum_v - box_volume) / box_volume;
  d.wall_area_error = std::abs(sum_w - box_surface) / box_surface;
  if (!(d.volume_error <= PowerDiagram::invariant_tolerance)) {
    diag << "sum of cell volumes " << sum_v << " differs from the box volume " << box_volume
         << " by " << d.volume_error << " relative; ";
    d.invariants_ok = false;
  }
  if (!(d.wall_area_error <= PowerDiagram::invariant_tolerance)) {
    diag << "sum of wall areas " << sum_w << " differs from the box surface " << box_surface
         << " by " << d.wall_area_error << " relative; ";
    d.invariants_ok = false;
  }
  // Each plane is tiled by the caps of the cells that reach it.
  for (int k = 0; k < 6; ++k) {
    const int a = k >> 1;
    const double plane_area = box[(a + 1) % 3] * box[(a + 2) % 3];
    double sum_k = 0;
    for (std::int64_t i = 0; i < n; ++i) sum_k += d.wall_area_by_plane[i][k];
    if (!(std::abs(sum_k - plane_area) <= PowerDiagram::invariant_tolerance * plane_area)) {
      diag << "wall areas on plane " << k << " sum to " << sum_k << ", the plane has " << plane_area
           << "; ";
      d.invariants_ok = false;
    }
  }
  d.diagnostics = diag.str();
  if (!d.diagnostics.empty()) d.diagnostics.resize(d.diagnostics.size() - 2);
  d.wall_seconds = seconds_since(t_start);
  return d;
}

}  // namespace

PowerDiagram compute_power_diagram(const std::vector<std::array<double, 3>>& centres,
                                   const std::vector<double>& radii, std::array<double, 3> box,
                                   double zero_face_tolerance) {
  const auto t_start = std::chrono::steady_clock::now();
  if (radii.size() != centres.size() || centres.empty())
    return compute_unscaled(centres, radii, box, zero_face_tolerance);  // it reports the error
  // Lattices: in units of the lattice step the centres are small integers, so every degenerate
  // (cospherical) power test is computed exactly by CGAL's interval filter and decided by its
  // symbolic perturbation, instead of falling back to multiprecision on the round-off of
  // i * 0.01. The result is the diagram of the exact lattice (within 1e-12 of the input).
  const double g = lattice_step(centres, box);
  if (g == 0) return compute_unscaled(centres, radii, box, zero_face_tolerance);
  std::vector<std::array<double, 3>> snapped(centres.size());
  for (std::size_t i = 0; i < centres.size(); ++i)
    for (int a = 0; a < 3; ++a) snapped[i][a] = std::round(centres[i][a] / g);
  std::vector<double> scaled_radii(radii.size());
  for (std::size_t i = 0; i < radii.size(); ++i) scaled_radii[i] = radii[i] / g;
  std::array<double, 3> scaled_box;
  for (int a = 0; a < 3; ++a) scaled_box[a] = std::round(box[a] / g);
  PowerDiagram d = compute_unscaled(snapped, scaled_radii, scaled_box, zero_face_tolerance);
  const double g2 = g * g, g3 = g2 * g;
  for (PowerFace& f : d.faces) f.area *= g2;
  for (double& v : d.cell_volume) v *= g3;
  for (double& w : d.wall_area) w *= g2;
  for (auto& planes : d.wall_area_by_plane)
    for (double& w : planes) w *= g2;
  for (double& w : d.face_area) w *= g2;
  d.box = box;
  d.lattice_step = g;
  d.wall_seconds = seconds_since(t_start);
  return d;
}

}  // namespace demfem::compare
