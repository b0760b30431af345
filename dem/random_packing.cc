#include "dem/random_packing.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <stdexcept>

namespace demfem::dem {

namespace {

constexpr double kPi = 3.14159265358979323846;

double ball_volume(double r) {
  return 4.0 / 3.0 * kPi * r * r * r;
}

// xoshiro256** seeded by splitmix64: a fixed, documented generator so that a seed gives the
// same packing with any standard library (std::normal_distribution is implementation-defined).
class Rng {
 public:
  explicit Rng(std::uint64_t seed) {
    for (auto& s : state_) s = splitmix64(seed);
  }
  std::uint64_t next() {
    const std::uint64_t result = rotl(state_[1] * 5, 7) * 9;
    const std::uint64_t t = state_[1] << 17;
    state_[2] ^= state_[0];
    state_[3] ^= state_[1];
    state_[1] ^= state_[2];
    state_[0] ^= state_[3];
    state_[2] ^= t;
    state_[3] = rotl(state_[3], 45);
    return result;
  }
  double uniform() { return double(next() >> 11) * 0x1.0p-53; }  // [0, 1)
  double normal() {  // Box–Muller, one value per call (keeps the stream simple)
    const double u1 = 1.0 - uniform();  // (0, 1]
    const double u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2);
  }

 private:
  static std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  static std::uint64_t splitmix64(std::uint64_t& x) {
    std::uint64_t z = (x += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }
  std::uint64_t state_[4];
};

void check_parameters(const RandomPackingParameters& p) {
  for (int k = 0; k < 3; ++k)
    if (!(p.box.size[k] > 0)) throw std::invalid_argument("random packing: box sides must be > 0");
  if (p.distribution == SizeDistribution::discrete) {
    if (p.discrete.empty()) throw std::invalid_argument("random packing: empty discrete list");
    for (const auto& [d, f] : p.discrete)
      if (!(d > 0) || !(f >= 0))
        throw std::invalid_argument("random packing: discrete sizes need d > 0, fraction >= 0");
  } else {
    if (!(p.mean_diameter > 0)) throw std::invalid_argument("random packing: mean_diameter <= 0");
    if (p.distribution == SizeDistribution::uniform && !(p.spread >= 0 && p.spread < 1))
      throw std::invalid_argument("random packing: uniform spread must be in [0, 1)");
    if (p.distribution == SizeDistribution::lognormal && !(p.spread >= 0))
      throw std::invalid_argument("random packing: lognormal spread must be >= 0");
  }
  if (p.sphere_count == 0 && !(p.target_porosity > 0 && p.target_porosity < 1))
    throw std::invalid_argument("random packing: target_porosity must be in (0, 1)");
}

// n diameters in draw order. Continuous distributions are drawn with unit mean and then
// rescaled to the exact sample mean; the discrete list is assigned by largest remainders
// (exact fractions) and shuffled.
std::vector<double> draw_diameter_sample(const RandomPackingParameters& p, std::size_t n,
                                         Rng& rng) {
  std::vector<double> d(n);
  if (p.distribution == SizeDistribution::discrete) {
    double total = 0;
    for (const auto& entry : p.discrete) total += entry.second;
    std::vector<std::size_t> count(p.discrete.size());
    std::vector<std::pair<double, std::size_t>> remainder;
    std::size_t assigned = 0;
    for (std::size_t k = 0; k < p.discrete.size(); ++k) {
      const double exact = n * p.discrete[k].second / total;
      count[k] = std::size_t(std::floor(exact));
      assigned += count[k];
      remainder.emplace_back(-(exact - count[k]), k);
    }
    std::sort(remainder.begin(), remainder.end());
    for (std::size_t r = 0; assigned < n; ++r, ++assigned) ++count[remainder[r].second];
    std::size_t at = 0;
    for (std::size_t k = 0; k < count.size(); ++k)
      for (std::size_t c = 0; c < count[k]; ++c) d[at++] = p.discrete[k].first;
    for (std::size_t i = n; i > 1; --i)  // Fisher–Yates with our own generator
      std::swap(d[i - 1], d[std::size_t(rng.uniform() * i)]);
    return d;
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (p.distribution == SizeDistribution::uniform) {
      d[i] = 1.0 + p.spread * (2.0 * rng.uniform() - 1.0);
    } else {
      // Truncated at ±3σ so that one huge sphere cannot set the cell size.
      double z;
      do z = rng.normal();
      while (std::abs(z) > 3.0);
      d[i] = std::exp(p.spread * z);
    }
  }
  if (n == 0) return d;
  const double mean = std::accumulate(d.begin(), d.end(), 0.0) / double(n);
  for (double& x : d) x *= p.mean_diameter / mean;
  return d;
}

// Expected fraction of the ball volume inside the box for centres spread uniformly: each face
// cuts on average 3r/(16 L) of a ball of radius r (integral of the cap volume over the depth),
// plus the face layer that relaxation presses onto the faces, calibrated on generated packings.
double expected_clipped_volume(const std::vector<double>& d, const Box& box) {
  constexpr double kFaceLoss = 0.375 * 1.35;  // per axis, × r / L; 1.35 from the face layer
  double v = 0;
  for (double x : d) {
    const double r = 0.5 * x;
    double inside = 1.0;
    for (int k = 0; k < 3; ++k) inside -= kFaceLoss * r / box.size[k];
    v += ball_volume(r) * std::max(0.5, inside);
  }
  return v;
}

// Sphere count that gives target_porosity by clipped sphere volume: start from a rough count
// and correct it twice with the drawn sizes (the stream is the same for every trial count).
std::size_t sphere_count_for(const RandomPackingParameters& p) {
  if (p.sphere_count > 0) return p.sphere_count;
  const double solid = (1.0 - p.target_porosity) * p.box.volume();
  Rng probe_rng(p.seed);
  const std::vector<double> probe = draw_diameter_sample(p, 1000, probe_rng);
  std::size_t n = std::max<std::size_t>(
      1, std::size_t(std::llround(1000 * solid / expected_clipped_volume(probe, p.box))));
  for (int pass = 0; pass < 2; ++pass) {
    Rng rng(p.seed);
    const double v = expected_clipped_volume(draw_diameter_sample(p, n, rng), p.box);
    n = std::max<std::size_t>(1, std::size_t(std::llround(n * solid / v)));
  }
  return n;
}

// Pairs of spheres that may touch before the next rebuild: centre distance below
// R1 + R2 + skin. Counting-sort cell list, O(N).
void build_neighbour_pairs(const std::vector<Vec3>& x, const std::vector<double>& r, double skin,
                           const Box& box,
                           std::vector<std::pair<std::int32_t, std::int32_t>>& pairs) {
  const std::size_t n = x.size();
  pairs.clear();
  if (n == 0) return;
  const double r_max = *std::max_element(r.begin(), r.end());
  const double cell = 2.0 * r_max + skin;
  int cells[3];
  for (int k = 0; k < 3; ++k)
    cells[k] = std::max(1, std::min(1 << 9, int(std::floor(box.size[k] / cell))));
  auto cell_of = [&](const Vec3& p, int k) {
    return std::clamp(int(p[k] / box.size[k] * cells[k]), 0, cells[k] - 1);
  };
  const std::size_t cell_count = std::size_t(cells[0]) * cells[1] * cells[2];
  std::vector<std::int32_t> start(cell_count + 1, 0), sorted(n), cell_index(n);
  for (std::size_t s = 0; s < n; ++s) {
    cell_index[s] =
        std::int32_t((std::size_t(cell_of(x[s], 2)) * cells[1] + cell_of(x[s], 1)) * cells[0] +
                     cell_of(x[s], 0));
    ++start[cell_index[s] + 1];
  }
  std::partial_sum(start.begin(), start.end(), start.begin());
  std::vector<std::int32_t> fill(start.begin(), start.end() - 1);
  for (std::size_t s = 0; s < n; ++s) sorted[fill[cell_index[s]]++] = std::int32_t(s);
  for (std::size_t a = 0; a < n; ++a) {
    const int ca[3] = {cell_of(x[a], 0), cell_of(x[a], 1), cell_of(x[a], 2)};
    for (int cz = std::max(0, ca[2] - 1); cz <= std::min(cells[2] - 1, ca[2] + 1); ++cz)
      for (int cy = std::max(0, ca[1] - 1); cy <= std::min(cells[1] - 1, ca[1] + 1); ++cy)
        for (int cx = std::max(0, ca[0] - 1); cx <= std::min(cells[0] - 1, ca[0] + 1); ++cx) {
          const std::size_t c = (std::size_t(cz) * cells[1] + cy) * cells[0] + cx;
          for (std::int32_t q = start[c]; q < start[c + 1]; ++q) {
            const std::int32_t b = sorted[q];
            if (std::size_t(b) <= a) continue;
            const double reach = r[a] + r[b] + skin;
            const Vec3 dx = x[b] - x[a];
            if (dot(dx, dx) < reach * reach) pairs.emplace_back(std::int32_t(a), b);
          }
        }
  }
  std::sort(pairs.begin(), pairs.end());  // a fixed order whatever the cell layout
}

// Net harmonic overlap force (unit stiffness, in metres of overlap) on every sphere. Serial over
// the pair list so that the sums are bitwise reproducible.
void overlap_forces(const std::vector<Vec3>& x, const std::vector<double>& r,
                    const std::vector<std::pair<std::int32_t, std::int32_t>>& pairs,
                    std::vector<Vec3>& force) {
  std::fill(force.begin(), force.end(), Vec3{});
  for (const auto& [a, b] : pairs) {
    const Vec3 dx = x[b] - x[a];
    const double dist2 = dot(dx, dx);
    const double rsum = r[a] + r[b];
    if (dist2 >= rsum * rsum) continue;
    const double dist = std::sqrt(dist2);
    // Coincident centres (only possible by chance at the start): push along x.
    const Vec3 n = dist > 1e-12 * rsum ? (1.0 / dist) * dx : Vec3{1, 0, 0};
    const Vec3 f = (rsum - dist) * n;
    force[b] += f;
    force[a] -= f;
  }
}

// A centre on a face is held there by the face: its outward force is the face's reaction, not
// a residual. Projecting it out gives the constrained gradient; returns the largest residual.
double project_on_faces(const std::vector<Vec3>& x, const Box& box, std::vector<Vec3>& force) {
  double max_force2 = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    for (int k = 0; k < 3; ++k)
      if ((x[i][k] <= 0 && force[i][k] < 0) || (x[i][k] >= box.size[k] && force[i][k] > 0))
        force[i][k] = 0;
    max_force2 = std::max(max_force2, dot(force[i], force[i]));
  }
  return std::sqrt(max_force2);
}

// FIRE minimiser state (Bitzek et al., PRL 97, 170201, 2006), unit masses.
struct Fire {
  double dt = 0.1, dt_max = 0.3, alpha = 0.1;
  int steps_since_negative = 0;
  static constexpr double kAlphaStart = 0.1, kFAlpha = 0.99, kFInc = 1.1, kFDec = 0.5;
  static constexpr int kNMin = 5;
};

// One FIRE step: mix velocities towards the force, restart on uphill motion, move, and keep
// the centres in the box (a clamped centre loses its outward velocity: it sits on the face).
// Returns the largest displacement of this step.
double fire_step(Fire& fire, std::vector<Vec3>& x, std::vector<Vec3>& v,
                 const std::vector<Vec3>& force, const Box& box) {
  double power = 0, v2 = 0, f2 = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    power += dot(force[i], v[i]);
    v2 += dot(v[i], v[i]);
    f2 += dot(force[i], force[i]);
  }
  if (power > 0) {
    const double mix = f2 > 0 ? fire.alpha * std::sqrt(v2 / f2) : 0.0;
    for (std::size_t i = 0; i < x.size(); ++i) v[i] = (1.0 - fire.alpha) * v[i] + mix * force[i];
    if (++fire.steps_since_negative > Fire::kNMin) {
      fire.dt = std::min(fire.dt * Fire::kFInc, fire.dt_max);
      fire.alpha *= Fire::kFAlpha;
    }
  } else {
    for (Vec3& vi : v) vi = Vec3{};
    fire.steps_since_negative = 0;
    fire.dt *= Fire::kFDec;
    fire.alpha = Fire::kAlphaStart;
  }
  double max_move2 = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    v[i] += fire.dt * force[i];
    const Vec3 old = x[i];
    x[i] += fire.dt * v[i];
    for (int k = 0; k < 3; ++k) {
      if (x[i][k] < 0) {
        x[i][k] = 0;
        v[i][k] = 0;
      } else if (x[i][k] > box.size[k]) {
        x[i][k] = box.size[k];
        v[i][k] = 0;
      }
    }
    const Vec3 moved = x[i] - old;
    max_move2 = std::max(max_move2, dot(moved, moved));
  }
  return std::sqrt(max_move2);
}

}  // namespace

std::vector<double> draw_diameters(const RandomPackingParameters& parameters) {
  check_parameters(parameters);
  Rng rng(parameters.seed);
  return draw_diameter_sample(parameters, sphere_count_for(parameters), rng);
}

namespace {

// Generates n spheres: diameters, random centres, then growth + FIRE relaxation.
Packing generate(const RandomPackingParameters& p, std::size_t n, RandomPackingReport& rep) {
  // One stream: diameters first (identical to draw_diameters), then the initial centres.
  Rng rng(p.seed);
  const std::vector<double> diameter = draw_diameter_sample(p, n, rng);
  Packing packing;
  packing.box = p.box;
  packing.kind = "random";
  packing.seed = p.seed;
  packing.radius.resize(n);
  for (std::size_t i = 0; i < n; ++i) packing.radius[i] = 0.5 * diameter[i];
  std::vector<Vec3>& x = packing.position;
  x.resize(n);
  for (Vec3& c : x)
    for (int k = 0; k < 3; ++k) c[k] = rng.uniform() * p.box.size[k];
  if (n == 0) return packing;

  const double mean_d = std::accumulate(diameter.begin(), diameter.end(), 0.0) / double(n);
  const double r_max = 0.5 * *std::max_element(diameter.begin(), diameter.end());
  const double skin = 0.3 * mean_d;
  std::vector<Vec3> v(n), force(n);
  std::vector<double> r(n);
  std::vector<std::pair<std::int32_t, std::int32_t>> pairs;
  Fire fire;
  double moved_since_build = 2.0 * skin;  // forces a build on the first iteration
  double scale_at_build = 0;
  double max_force = 0;
  int it = 0;
  for (; it < p.max_iterations; ++it) {
    // Growth: the radii rise geometrically from initial_scale to 1 over growth_iterations,
    // so that the spheres arrange themselves while still loose (as in Lubachevsky–Stillinger).
    const double progress =
        p.growth_iterations > 0 ? std::min(1.0, double(it) / double(p.growth_iterations)) : 1.0;
    const double scale = std::pow(p.initial_scale, 1.0 - progress);
    for (std::size_t i = 0; i < n; ++i) r[i] = scale * packing.radius[i];
    // Rebuild when a pair outside the list could have come into contact: two spheres each
    // moved by up to moved_since_build, and every sum of radii grew by up to 2 Δscale r_max.
    if (2.0 * moved_since_build + 2.0 * (scale - scale_at_build) * r_max >= skin) {
      build_neighbour_pairs(x, r, skin, p.box, pairs);
      ++rep.neighbour_list_builds;
      moved_since_build = 0;
      scale_at_build = scale;
    }
    overlap_forces(x, r, pairs, force);
    max_force = project_on_faces(x, p.box, force);
    if (progress >= 1.0 && max_force < p.force_tolerance * mean_d) {
      rep.converged = true;
      break;
    }
    moved_since_build += fire_step(fire, x, v, force, p.box);
  }
  rep.iterations += it;
  rep.max_residual = max_force / mean_d;
  return packing;
}

// The first s > 0 at which a sphere of radius r moving from x along the unit vector u touches
// the sphere (c, rc); infinite if it never does.
double first_contact(Vec3 x, Vec3 u, double r, Vec3 c, double rc) {
  const Vec3 d = x - c;
  const double reach = r + rc, b = dot(d, u), q = dot(d, d) - reach * reach;
  const double discriminant = b * b - q;
  if (discriminant < 0) return INFINITY;
  const double s = -b - std::sqrt(discriminant);
  return s > 0 ? s : INFINITY;
}

// settle_rattlers: each sphere without a bond at `tolerance` moves towards its nearest
// neighbour (by gap) until it touches the first sphere on that line.
int settle_rattlers(Packing& packing, double tolerance) {
  const BondList bonds = find_bonds(packing, tolerance);
  const std::vector<int> coordination = dem::coordination(bonds, packing.size());
  int moved = 0;
  for (std::size_t i = 0; i < packing.size(); ++i) {
    if (coordination[i] > 0) continue;
    const Vec3 x = packing.position[i];
    const double r = packing.radius[i];
    std::size_t nearest = i;
    double best = INFINITY;
    for (std::size_t k = 0; k < packing.size(); ++k) {
      const double gap = k == i ? INFINITY : norm(packing.position[k] - x) - r - packing.radius[k];
      if (gap < best) best = gap, nearest = k;
    }
    if (nearest == i || !(best > 0)) continue;
    const Vec3 to = packing.position[nearest] - x;
    const Vec3 u = (1.0 / norm(to)) * to;
    double travel = INFINITY;
    for (std::size_t k = 0; k < packing.size(); ++k)
      if (k != i)
        travel = std::min(travel, first_contact(x, u, r, packing.position[k], packing.radius[k]));
    if (!std::isfinite(travel)) continue;
    // Inside the box: x and the neighbour's centre are, and the box is convex.
    packing.position[i] = x + travel * u;
    ++moved;
  }
  return moved;
}

}  // namespace

Packing random_packing(const RandomPackingParameters& p, RandomPackingReport* report) {
  const auto t0 = std::chrono::steady_clock::now();
  check_parameters(p);
  RandomPackingReport rep;
  std::size_t n = sphere_count_for(p);
  Packing packing = generate(p, n, rep);
  // The face layer makes the clipped volume hard to predict (it grows with the count):
  // up to three corrective generations, the count scaled by the solid-volume error each time.
  for (int pass = 0; pass < 3 && p.sphere_count == 0 && n > 0; ++pass) {
    double clipped = 0;
    for (std::size_t i = 0; i < n; ++i)
      clipped += ball_volume_in_box(packing.position[i], packing.radius[i], p.box);
    const double wanted = (1.0 - p.target_porosity) * p.box.volume();
    const std::size_t corrected =
        std::max<std::size_t>(1, std::size_t(std::llround(n * wanted / clipped)));
    if (std::abs(clipped / wanted - 1.0) < 0.002 || corrected == n) break;
    rep = RandomPackingReport{};
    n = corrected;
    packing = generate(p, n, rep);
  }
  if (p.settle_rattlers) rep.settled_rattlers = settle_rattlers(packing, p.bond_gap_tolerance);
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (report) *report = rep;
  return packing;
}

RandomPackingParameters paper_random_specimen() {
  RandomPackingParameters p;
  p.box = Box{{0.5, 0.5, 0.5}};
  p.mean_diameter = 0.02;
  p.distribution = SizeDistribution::lognormal;
  p.spread = 0.4915;
  p.sphere_count = 11511;
  p.target_porosity = 0.25;
  p.seed = 20150611;
  p.bond_gap_tolerance = 0.8;
  return p;
}

// ---------------------------------------------------------------------------------------------
// Statistics

namespace {

// Volume of the ball {|p| < r} with p_k > -h_k for the three axes (h_k = distance of the
// centre to the one face it may cross, +inf if none), by Gauss–Legendre quadrature over z
// of the disc ∩ quadrant area, which is itself integrated in x in closed form.
// Gauss–Legendre on [a, b] after the substitution x = ρ sin θ, which removes the square-root
// behaviour of chords at x = ±ρ; f is integrated over pieces split at its kinks.
template <class F>
double integrate_over_circle(double rho, double x0, std::vector<double> kinks, F f) {
  constexpr int kNodes = 8;
  static const double gx[kNodes] = {-0.9602898564975363, -0.7966664774136267, -0.5255324099163290,
                                    -0.1834346424956498, 0.1834346424956498,  0.5255324099163290,
                                    0.7966664774136267,  0.9602898564975363};
  static const double gw[kNodes] = {0.1012285362903763, 0.2223810344533745, 0.3137066458778873,
                                    0.3626837833783620, 0.3626837833783620, 0.3137066458778873,
                                    0.2223810344533745, 0.1012285362903763};
  std::vector<double> t = {std::asin(std::clamp(x0 / rho, -1.0, 1.0)), 0.5 * kPi};
  for (double k : kinks)
    if (k > x0 && k < rho) t.push_back(std::asin(k / rho));
  std::sort(t.begin(), t.end());
  double sum = 0;
  for (std::size_t s = 0; s + 1 < t.size(); ++s) {
    const double half = 0.5 * (t[s + 1] - t[s]), mid = 0.5 * (t[s + 1] + t[s]);
    for (int sub = 0; sub < 2; ++sub) {  // two panels per piece
      const double m = mid + (sub - 0.5) * half, h = 0.5 * half;
      for (int g = 0; g < kNodes; ++g) {
        const double th = m + h * gx[g];
        sum += h * gw[g] * f(rho * std::sin(th)) * rho * std::cos(th);
      }
    }
  }
  return sum;
}

// Area of {x² + y² < ρ², x > −hx, y > −hy} (h = +inf for an uncut side).
double quadrant_disc_area(double rho, double hx, double hy) {
  if (rho <= 0) return 0;
  const double x0 = std::max(-rho, -hx);
  if (x0 >= rho) return 0;
  auto chord = [&](double x) {
    const double s = std::sqrt(std::max(0.0, rho * rho - x * x));
    return s + std::min(s, hy);
  };
  std::vector<double> kinks;
  if (hy < rho) {  // where y = −hy meets the circle
    const double c = std::sqrt(rho * rho - hy * hy);
    kinks = {-c, c};
  }
  return integrate_over_circle(rho, x0, kinks, chord);
}

double cap_volume(double r, double depth_inside) {
  // Ball ∩ {p_k > −h}: the full ball less the cap of height r − h beyond the plane.
  const double cap = r - depth_inside;
  if (cap <= 0) return ball_volume(r);
  if (cap >= 2 * r) return 0;
  return ball_volume(r) - kPi * cap * cap * (3 * r - cap) / 3.0;
}

}  // namespace

double ball_volume_in_box(const Vec3& c, double r, const Box& box) {
  // Distance from the centre to the face it is nearest on each axis; a ball larger than half
  // the box is not supported (never the case for a specimen).
  double h[3];
  int cut = 0, axis = 0;
  for (int k = 0; k < 3; ++k) {
    const double lo = c[k], hi = box.size[k] - c[k];
    h[k] = std::min(lo, hi);
    if (h[k] < r) {
      ++cut;
      axis = k;
    } else {
      h[k] = INFINITY;
    }
  }
  if (cut == 0) return ball_volume(r);
  if (cut == 1) return cap_volume(r, h[axis]);
  // Two or three faces: integrate the disc ∩ quadrant area over the third axis.
  // Integrate along an uncut axis when there is one (smooth integrand), else along z.
  int zk = 2;
  if (std::isinf(h[0])) zk = 0;
  if (std::isinf(h[1])) zk = 1;
  const int xk = (zk + 1) % 3, yk = (zk + 2) % 3;
  const double z0 = std::max(-r, -h[zk]);
  // Slice areas change form where the disc radius passes hx, hy or the corner distance.
  std::vector<double> kinks;
  for (double reach : {h[xk], h[yk], std::hypot(h[xk], h[yk])})
    if (reach < r) {
      const double zc = std::sqrt(r * r - reach * reach);
      kinks.push_back(-zc);
      kinks.push_back(zc);
    }
  const double volume = integrate_over_circle(r, z0, kinks, [&](double z) {
    return quadrant_disc_area(std::sqrt(std::max(0.0, r * r - z * z)), h[xk], h[yk]);
  });
  return volume;
}

namespace {

// Volume of the lens shared by two balls at centre distance `dist` (0 if apart; the smaller
// ball if one contains the other).
double lens_volume(double r1, double r2, double dist) {
  if (dist >= r1 + r2) return 0;
  if (dist <= std::abs(r1 - r2)) return ball_volume(std::min(r1, r2));
  const double s = r1 + r2 - dist;
  return kPi * s * s * (dist * dist + 2 * dist * (r1 + r2) - 3 * (r1 - r2) * (r1 - r2)) /
         (12 * dist);
}

// Eigenvalues (ascending) of a symmetric 3x3 tensor by cyclic Jacobi rotations: the library
// does not link Eigen, and the closed (trigonometric) form loses digits at near-degenerate
// eigenvalues, which is exactly the isotropic case we care about.
std::array<double, 3> eigenvalues(const SymTensor& t) {
  double a[3][3] = {{t.xx, t.xy, t.xz}, {t.xy, t.yy, t.yz}, {t.xz, t.yz, t.zz}};
  for (int sweep = 0; sweep < 50; ++sweep) {
    const double off = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
    if (off < 1e-30 * (a[0][0] * a[0][0] + a[1][1] * a[1][1] + a[2][2] * a[2][2]) + 1e-300) break;
    for (int p = 0; p < 2; ++p)
      for (int q = p + 1; q < 3; ++q) {
        if (a[p][q] == 0) continue;
        const double theta = 0.5 * (a[q][q] - a[p][p]) / a[p][q];
        const double tan =
            (theta >= 0 ? 1.0 : -1.0) / (std::abs(theta) + std::sqrt(theta * theta + 1));
        const double c = 1 / std::sqrt(tan * tan + 1), sn = tan * c;
        for (int k = 0; k < 3; ++k) {  // A ← A J (columns p, q)
          const double akp = a[k][p], akq = a[k][q];
          a[k][p] = c * akp - sn * akq;
          a[k][q] = sn * akp + c * akq;
        }
        for (int k = 0; k < 3; ++k) {  // A ← Jᵀ A (rows p, q)
          const double apk = a[p][k], aqk = a[q][k];
          a[p][k] = c * apk - sn * aqk;
          a[q][k] = sn * apk + c * aqk;
        }
      }
  }
  std::array<double, 3> e = {a[0][0], a[1][1], a[2][2]};
  std::sort(e.begin(), e.end());
  return e;
}

bool ball_reaches_face(const Vec3& c, double r, const Box& box) {
  for (int k = 0; k < 3; ++k)
    if (c[k] < r || box.size[k] - c[k] < r) return true;
  return false;
}

double distance_to_nearest_face(const Vec3& c, const Box& box) {
  double h = INFINITY;
  for (int k = 0; k < 3; ++k) h = std::min({h, c[k], box.size[k] - c[k]});
  return h;
}

void size_and_porosity(const Packing& p, const BondList& bonds, PackingStatistics& s) {
  const std::size_t n = p.size();
  double sum_d = 0, sum_d3 = 0, v_full = 0, v_clipped = 0;
  s.min_diameter = INFINITY;
  s.max_diameter = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double r = p.radius[i], d = 2 * r;
    sum_d += d;
    sum_d3 += d * d * d;
    s.min_diameter = std::min(s.min_diameter, d);
    s.max_diameter = std::max(s.max_diameter, d);
    v_full += ball_volume(r);
    v_clipped += ball_volume_in_box(p.position[i], r, p.box);
  }
  double v_lens = 0;
  for (std::size_t b = 0; b < bonds.size(); ++b)
    v_lens += lens_volume(p.radius[bonds.i[b]], p.radius[bonds.j[b]], bonds.initial_length[b]);
  const double box_volume = p.box.volume();
  s.mean_diameter = n ? sum_d / n : 0;
  s.volume_diameter = n ? std::cbrt(sum_d3 / n) : 0;
  if (n == 0) s.min_diameter = 0;
  s.porosity_full_spheres = 1 - v_full / box_volume;
  s.porosity_sphere_volume = 1 - v_clipped / box_volume;
  s.porosity_overlap_corrected = 1 - (v_clipped - v_lens) / box_volume;
}

void coordination_statistics(const Packing& p, const BondList& bonds, PackingStatistics& s) {
  const std::size_t n = p.size();
  const std::vector<int> z = coordination(bonds, n);
  std::size_t interior = 0, interior_bonds = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (std::size_t(z[i]) >= s.coordination_histogram.size())
      s.coordination_histogram.resize(z[i] + 1, 0);
    ++s.coordination_histogram[z[i]];
    if (!ball_reaches_face(p.position[i], p.radius[i], p.box)) {
      ++interior;
      interior_bonds += z[i];
    }
  }
  s.coordination_mean = n ? 2.0 * bonds.size() / n : 0;
  s.coordination_interior_mean = interior ? double(interior_bonds) / interior : 0;
}

void overlap_statistics(const Packing& p, const BondList& bonds, PackingStatistics& s) {
  constexpr double kTouching = 1e-6;
  double sum = 0, sum_positive = 0;
  std::size_t positive = 0, touching = 0;
  for (std::size_t b = 0; b < bonds.size(); ++b) {
    const double r1 = p.radius[bonds.i[b]], r2 = p.radius[bonds.j[b]];
    const double gamma = bonds.initial_overlap[b];
    const double relative = gamma / (0.5 * (r1 + r2));
    sum += relative;
    // Relaxed contacts touch to round-off; only a real overlap counts as one.
    if (relative > kTouching) {
      ++positive;
      sum_positive += relative;
      s.overlap_max = std::max(s.overlap_max, relative);
      s.overlap_max_smaller_radius =
          std::max(s.overlap_max_smaller_radius, gamma / std::min(r1, r2));
    } else if (relative < -kTouching) {
      s.gap_max = std::max(s.gap_max, -relative);
    } else {
      ++touching;
    }
  }
  const std::size_t nb = bonds.size();
  s.overlap_mean = nb ? sum / nb : 0;
  s.overlap_mean_positive = positive ? sum_positive / positive : 0;
  s.overlapping_bond_fraction = nb ? double(positive) / nb : 0;
  s.touching_bond_fraction = nb ? double(touching) / nb : 0;
}

void fabric_statistics(const Packing& p, const BondList& bonds, PackingStatistics& s) {
  SymTensor all, interior;
  std::size_t interior_count = 0;
  for (std::size_t b = 0; b < bonds.size(); ++b) {
    const std::int32_t i = bonds.i[b], j = bonds.j[b];
    const Vec3 d = p.position[j] - p.position[i];
    const double len = norm(d);
    if (len <= 0) continue;
    const Vec3 u = (1.0 / len) * d;
    all += symmetric_outer(u, u);
    if (!ball_reaches_face(p.position[i], p.radius[i], p.box) &&
        !ball_reaches_face(p.position[j], p.radius[j], p.box)) {
      interior += symmetric_outer(u, u);
      ++interior_count;
    }
  }
  if (bonds.size()) s.fabric_eigenvalues = eigenvalues((1.0 / bonds.size()) * all);
  if (interior_count)
    s.fabric_interior_eigenvalues = eigenvalues((1.0 / interior_count) * interior);
}

void wall_statistics(const Packing& p, PackingStatistics& s) {
  const std::size_t n = p.size();
  std::size_t on_face = 0, cut = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double r = p.radius[i];
    if (distance_to_nearest_face(p.position[i], p.box) <= 1e-6 * r) ++on_face;
    if (ball_reaches_face(p.position[i], r, p.box)) ++cut;
  }
  s.face_centre_fraction = n ? double(on_face) / n : 0;
  s.face_cut_fraction = n ? double(cut) / n : 0;
  if (n == 0) return;

  // Slabs of a quarter mean diameter out to 6 mean diameters (or half the smallest side).
  const double bin = 0.25 * s.mean_diameter;
  const double half_min_side = 0.5 * std::min({p.box.size.x, p.box.size.y, p.box.size.z});
  const int bins = std::max(1, int(std::min(half_min_side, 6 * s.mean_diameter) / bin));
  auto shell_volume = [&](double a, double b) {  // {a <= distance to nearest face < b}
    auto inner = [&](double t) {
      double v = 1;
      for (int k = 0; k < 3; ++k) v *= std::max(0.0, p.box.size[k] - 2 * t);
      return v;
    };
    return inner(a) - inner(b);
  };
  std::vector<double> count(bins, 0);
  double bulk_count = 0;
  const double bulk_from = 3 * s.mean_diameter;
  for (const Vec3& c : p.position) {
    const double h = distance_to_nearest_face(c, p.box);
    const int k = int(h / bin);
    if (k < bins) count[k] += 1;
    if (h >= bulk_from) bulk_count += 1;
  }
  const double bulk_volume = shell_volume(bulk_from, half_min_side);
  s.wall_profile_bin = bin;
  s.wall_profile.assign(bins, 0);
  if (bulk_count == 0 || bulk_volume <= 0) return;  // box too small for a bulk
  const double bulk_density = bulk_count / bulk_volume;
  for (int k = 0; k < bins; ++k) {
    const double v = shell_volume(k * bin, (k + 1) * bin);
    if (v <= 0) continue;
    s.wall_profile[k] = count[k] / v / bulk_density;
    if (k * bin < 2 * s.mean_diameter) continue;
    s.wall_ordering = std::max(s.wall_ordering, std::abs(s.wall_profile[k] - 1));
    // Poisson noise of the bin's count, for judging wall_ordering.
    s.wall_ordering_noise = std::max(s.wall_ordering_noise, 1 / std::sqrt(bulk_density * v));
  }
}

}  // namespace

PackingStatistics packing_statistics(const Packing& packing, const BondList& bonds) {
  PackingStatistics s;
  s.count = packing.size();
  s.bond_count = bonds.size();
  size_and_porosity(packing, bonds, s);
  coordination_statistics(packing, bonds, s);
  overlap_statistics(packing, bonds, s);
  fabric_statistics(packing, bonds, s);
  wall_statistics(packing, s);
  return s;
}

}  // namespace demfem::dem
