// The communication a distributed run would need (docs/distributed.md, reports/scaling.md): the
// paper's staggered cube of `side` lattice cells (d = 2 cm), cut along the Morton curve into P
// parts; per P the owned spheres, ghost spheres and neighbour parts (max and mean over parts).
//   build/bench/dem/partition_stats SIDE P [P ...]   (JSON on stdout)
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <numeric>
#include <vector>

#include "dem/area_models.h"
#include "dem/partition.h"

using namespace demfem;
using namespace demfem::dem;

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: partition_stats SIDE P [P ...]\n");
    return 2;
  }
  const int side = std::atoi(argv[1]);
  const double d = 0.02, L = d * side;
  Packing p = staggered_packing({{L, L, L}}, d, d);
  BondList b = find_bonds(p, 1e-6);
  std::vector<double> areas = bond_areas(p, b, AreaOptions{});
  const UcsModel m = make_ucs_model(std::move(p), std::move(b), std::move(areas),
                                    Material{1e9, 0.2, 2500}, ModelOptions{});
  std::printf("{\"side\": %d, \"spheres\": %zu, \"bonds\": %zu, \"parts\": [", side, m.spheres(),
              m.bonds.size());
  for (int k = 2; k < argc; ++k) {
    const int parts = std::atoi(argv[k]);
    const PartitionCost c = partition_cost(m, partition_spheres(m, parts), parts);
    auto max = [](const std::vector<long>& v) { return *std::max_element(v.begin(), v.end()); };
    auto mean = [](const std::vector<long>& v) {
      return double(std::accumulate(v.begin(), v.end(), 0L)) / double(v.size());
    };
    std::printf(
        "%s{\"P\": %d, \"owned_max\": %ld, \"owned_mean\": %.1f, \"ghosts_max\": %ld, "
        "\"ghosts_mean\": %.1f, \"neighbours_max\": %ld, \"neighbours_mean\": %.2f}",
        k > 2 ? ", " : "", parts, max(c.owned), mean(c.owned), max(c.ghosts), mean(c.ghosts),
        max(c.neighbours), mean(c.neighbours));
  }
  std::printf("]}\n");
  return 0;
}
