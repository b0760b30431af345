#include "dem/distributed_explicit.h"

#include <Epetra_Import.h>
#include <Epetra_Map.h>
#include <Epetra_MpiComm.h>
#include <Epetra_MultiVector.h>

#include <algorithm>
#include <chrono>
#include <memory>
#include <numeric>
#include <stdexcept>

#include "dem/partition.h"

namespace demfem::dem {
namespace {

// Per-sphere values as the columns of a multivector: which fields, in which columns.
struct SphereColumns {
  bool rotations = false;
  bool all = false;  // the whole state (gather), not only what the bond pass reads (ghosts)
  int count() const { return 12 + (rotations ? 3 : 0) + (all ? 3 + (rotations ? 3 : 0) : 0); }
};

void put3(Epetra_MultiVector& mv, int& c, int row, Vec3 v) {
  mv[c++][row] = v.x;
  mv[c++][row] = v.y;
  mv[c++][row] = v.z;
}
Vec3 get3(const Epetra_MultiVector& mv, int& c, int row) {
  Vec3 v{mv[c][row], mv[c + 1][row], mv[c + 2][row]};
  c += 3;
  return v;
}

void pack_sphere(Epetra_MultiVector& mv, const SphereColumns& cols, int row, const DemState& s,
                 std::size_t k) {
  int c = 0;
  put3(mv, c, row, s.u[k]);
  put3(mv, c, row, s.v[k]);
  const SymTensor& t = s.stress[k];
  for (double x : {t.xx, t.yy, t.zz, t.yz, t.xz, t.xy}) mv[c++][row] = x;
  if (cols.rotations) put3(mv, c, row, s.omega[k]);
  if (cols.all) {
    put3(mv, c, row, s.force[k]);
    if (cols.rotations) put3(mv, c, row, s.moment[k]);
  }
}

void unpack_sphere(const Epetra_MultiVector& mv, const SphereColumns& cols, int row, DemState& s,
                   std::size_t k) {
  int c = 0;
  s.u[k] = get3(mv, c, row);
  s.v[k] = get3(mv, c, row);
  SymTensor& t = s.stress[k];
  for (double* x : {&t.xx, &t.yy, &t.zz, &t.yz, &t.xz, &t.xy}) *x = mv[c++][row];
  if (cols.rotations) s.omega[k] = get3(mv, c, row);
  if (cols.all) {
    s.force[k] = get3(mv, c, row);
    if (cols.rotations) s.moment[k] = get3(mv, c, row);
  }
}

// The maps and importers of one partition.
class Exchange {
 public:
  Exchange(const UcsModel& whole, const ModelPart& part, MPI_Comm comm)
      : comm_(comm), whole_(whole), part_(part) {
    const std::vector<int>& gs = part.global_sphere;
    owned_map_ = std::make_unique<Epetra_Map>(-1, int(part.owned), gs.data(), 0, comm_);
    // The ghosts alone: the import then moves only what other ranks own (no local copies), and
    // only the owned spheres it exports are packed each step.
    ghost_map_ = std::make_unique<Epetra_Map>(-1, int(gs.size() - part.owned),
                                              gs.data() + part.owned, 0, comm_);
    ghost_import_ = std::make_unique<Epetra_Import>(*ghost_map_, *owned_map_);
    const int* exported = ghost_import_->ExportLIDs();
    exported_.assign(exported, exported + ghost_import_->NumExportIDs());
    std::sort(exported_.begin(), exported_.end());
    exported_.erase(std::unique(exported_.begin(), exported_.end()), exported_.end());
    ghost_cols_.rotations = whole.options.law.rotations;
    ghost_source_ = std::make_unique<Epetra_MultiVector>(*owned_map_, ghost_cols_.count());
    ghost_target_ = std::make_unique<Epetra_MultiVector>(*ghost_map_, ghost_cols_.count());
    for (std::size_t b = 0; b < part.global_bond.size(); ++b)
      if (part.owned_bond[b]) owned_bonds_.push_back(part.global_bond[b]);
    for (std::size_t k = 0; k < part.global_wall_bond.size(); ++k)
      if (std::size_t(part.model.wall_bonds[k].sphere) < part.owned)
        owned_walls_.push_back(part.global_wall_bond[k]);
  }

  // The ghosts' values from their owners (Insert: a copy, bit for bit).
  void ghosts(DemState& s) {
    const auto start = std::chrono::steady_clock::now();
    for (const int k : exported_) pack_sphere(*ghost_source_, ghost_cols_, k, s, std::size_t(k));
    ghost_target_->Import(*ghost_source_, *ghost_import_, Insert);
    for (std::size_t k = part_.owned; k < part_.global_sphere.size(); ++k)
      unpack_sphere(*ghost_target_, ghost_cols_, int(k - part_.owned), s, k);
    seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }

  // The whole state on every rank, from each rank's owned values.
  DemState gather(const DemState& local) const {
    const std::size_t ns = whole_.spheres(), nb = whole_.bonds.size();
    DemState all = initial_state(whole_);
    all.platen_travel = local.platen_travel;
    SphereColumns cols;
    cols.rotations = whole_.options.law.rotations;
    cols.all = true;
    std::vector<int> every(ns);
    std::iota(every.begin(), every.end(), 0);
    {
      Epetra_MultiVector source(*owned_map_, cols.count());
      for (std::size_t k = 0; k < part_.owned; ++k) pack_sphere(source, cols, int(k), local, k);
      const Epetra_Map replicated(-1, int(ns), every.data(), 0, comm_);
      Epetra_MultiVector target(replicated, cols.count());
      target.Import(source, Epetra_Import(replicated, *owned_map_), Insert);
      for (std::size_t k = 0; k < ns; ++k) unpack_sphere(target, cols, int(k), all, k);
    }
    {
      const bool springs = !all.bond_rotation.empty();
      const int count = 10 + (springs ? 3 : 0);
      const Epetra_Map owned(-1, int(owned_bonds_.size()), owned_bonds_.data(), 0, comm_);
      Epetra_MultiVector source(owned, count);
      int row = 0;
      for (std::size_t b = 0; b < part_.global_bond.size(); ++b) {
        if (!part_.owned_bond[b]) continue;
        int c = 0;
        put3(source, c, row, local.shear_displacement[b]);
        put3(source, c, row, local.previous_spring[b]);
        put3(source, c, row, local.tangential_force[b]);
        source[c++][row] = local.normal_force[b];
        if (springs) put3(source, c, row, local.bond_rotation[b]);
        ++row;
      }
      std::vector<int> bonds(nb);
      std::iota(bonds.begin(), bonds.end(), 0);
      const Epetra_Map replicated(-1, int(nb), bonds.data(), 0, comm_);
      Epetra_MultiVector target(replicated, count);
      target.Import(source, Epetra_Import(replicated, owned), Insert);
      for (std::size_t b = 0; b < nb; ++b) {
        int c = 0;
        all.shear_displacement[b] = get3(target, c, int(b));
        all.previous_spring[b] = get3(target, c, int(b));
        all.tangential_force[b] = get3(target, c, int(b));
        all.normal_force[b] = target[c++][int(b)];
        if (springs) all.bond_rotation[b] = get3(target, c, int(b));
      }
    }
    if (const std::size_t nw = whole_.wall_bonds.size(); nw > 0) {
      const Epetra_Map owned(-1, int(owned_walls_.size()), owned_walls_.data(), 0, comm_);
      Epetra_MultiVector source(owned, 1);
      int row = 0;
      for (std::size_t k = 0; k < part_.global_wall_bond.size(); ++k)
        if (std::size_t(part_.model.wall_bonds[k].sphere) < part_.owned)
          source[0][row++] = local.wall_normal_force[k];
      std::vector<int> walls(nw);
      std::iota(walls.begin(), walls.end(), 0);
      const Epetra_Map replicated(-1, int(nw), walls.data(), 0, comm_);
      Epetra_MultiVector target(replicated, 1);
      target.Import(source, Epetra_Import(replicated, owned), Insert);
      for (std::size_t k = 0; k < nw; ++k) all.wall_normal_force[k] = target[0][int(k)];
    }
    return all;
  }

  double seconds() const { return seconds_; }
  double bytes_per_step() const {
    const double ghosts = double(part_.global_sphere.size() - part_.owned);
    double total = ghosts;
    MPI_Allreduce(&ghosts, &total, 1, MPI_DOUBLE, MPI_SUM, comm_.Comm());
    return total * ghost_cols_.count() * sizeof(double);
  }

 private:
  Epetra_MpiComm comm_;
  const UcsModel& whole_;
  const ModelPart& part_;
  std::unique_ptr<Epetra_Map> owned_map_, ghost_map_;
  std::vector<int> exported_;  // owned spheres that some other rank holds as a ghost
  std::unique_ptr<Epetra_Import> ghost_import_;
  SphereColumns ghost_cols_;
  std::unique_ptr<Epetra_MultiVector> ghost_source_, ghost_target_;
  std::vector<int> owned_bonds_, owned_walls_;
  double seconds_ = 0;
};

}  // namespace

ExplicitResult run_ucs_explicit_distributed(const UcsModel& whole, const ExplicitOptions& options,
                                            MPI_Comm comm, const ProgressCallback& progress,
                                            const CheckpointHooks& checkpoints,
                                            DistributedStats* stats) {
  if (options.keep_reference_state)
    throw std::invalid_argument("the step spectrum needs the whole model on one rank");
  int rank = 0, size = 1;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &size);
  const std::vector<int> owner = partition_spheres(whole, size);
  const ModelPart part = model_part(whole, owner, rank);
  Exchange exchange(whole, part, comm);

  RunExchange run;
  run.whole = &whole;
  run.owned_spheres = part.owned;
  run.owned_bond = &part.owned_bond;
  run.ghosts = [&](DemState& s) { exchange.ghosts(s); };
  run.sum = [comm](std::vector<double>& v) {
    MPI_Allreduce(MPI_IN_PLACE, v.data(), int(v.size()), MPI_DOUBLE, MPI_SUM, comm);
  };
  run.max = [comm](double x) {
    double m = x;
    MPI_Allreduce(&x, &m, 1, MPI_DOUBLE, MPI_MAX, comm);
    return m;
  };

  CheckpointHooks hooks = checkpoints;
  DemState resume;
  if (checkpoints.resume_state) {
    resume = part_state(part, *checkpoints.resume_state);
    hooks.resume_state = &resume;
  }
  if (checkpoints.save)
    hooks.save = [&](const DemState& local, long step) {
      checkpoints.save(exchange.gather(local), step);
      // No rank goes on (or ends the job on a signal) before the checkpoint is written.
      MPI_Barrier(comm);
    };
  ExplicitResult r = run_ucs_explicit(part.model, options, progress, hooks, &run);
  r.state = exchange.gather(r.state);

  if (stats) {
    stats->ranks = size;
    const long mine[3] = {long(part.owned), long(part.global_sphere.size() - part.owned),
                          long(part.global_bond.size())};
    std::vector<long> all(3 * std::size_t(size));
    MPI_Allgather(mine, 3, MPI_LONG, all.data(), 3, MPI_LONG, comm);
    stats->owned_spheres.clear();
    stats->ghost_spheres.clear();
    stats->bonds.clear();
    for (int k = 0; k < size; ++k) {
      stats->owned_spheres.push_back(all[3 * std::size_t(k)]);
      stats->ghost_spheres.push_back(all[3 * std::size_t(k) + 1]);
      stats->bonds.push_back(all[3 * std::size_t(k) + 2]);
    }
    stats->exchange_seconds = exchange.seconds();
    stats->bytes_per_step = exchange.bytes_per_step();
  }
  return r;
}

}  // namespace demfem::dem
