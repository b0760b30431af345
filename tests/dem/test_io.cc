#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>

#include "common/errors.h"
#include "dem/bonds.h"
#include "dem/io.h"
#include "dem/packing.h"

using namespace demfem;
using namespace demfem::dem;

TEST(PackingFile, SavedAndReloadedGivesIdenticalBonds) {
  Packing p = staggered_packing({{0.1, 0.1, 0.1}}, 0.02, 0.02);
  p.radius[7] *= 1.01;  // not all equal
  const std::string path = testing::TempDir() + "packing_roundtrip.h5";
  write_packing(path, p);
  const Packing q = read_packing(path);
  ASSERT_EQ(q.size(), p.size());
  for (std::size_t s = 0; s < p.size(); ++s) {
    EXPECT_EQ(q.position[s].x, p.position[s].x);
    EXPECT_EQ(q.position[s].z, p.position[s].z);
    EXPECT_EQ(q.radius[s], p.radius[s]);
  }
  const BondList a = find_bonds(p, 1e-6), b = find_bonds(q, 1e-6);
  EXPECT_EQ(a.i, b.i);
  EXPECT_EQ(a.j, b.j);
  EXPECT_EQ(a.initial_length, b.initial_length);
  std::remove(path.c_str());
}

TEST(PackingFile, BadFilesAreRefusedWithFileError) {
  const std::string dir = testing::TempDir();
  EXPECT_THROW(read_packing(dir + "no_such_file.h5"), FileError);
  { std::ofstream(dir + "not_hdf5.h5") << "this is not HDF5"; }
  EXPECT_THROW(read_packing(dir + "not_hdf5.h5"), FileError);
  // Truncated: the first half of a valid file.
  Packing p = cartesian_packing({{0.05, 0.05, 0.05}}, 0.01, 0.01);
  write_packing(dir + "whole.h5", p);
  std::ifstream in(dir + "whole.h5", std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), {});
  std::ofstream(dir + "truncated.h5", std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  EXPECT_THROW(read_packing(dir + "truncated.h5"), FileError);
  // NaN coordinates, duplicate spheres, spheres outside the box.
  p.position[3].x = std::nan("");
  write_packing(dir + "nan.h5", p);
  EXPECT_THROW(read_packing(dir + "nan.h5"), FileError);
  p = cartesian_packing({{0.05, 0.05, 0.05}}, 0.01, 0.01);
  p.position[4] = p.position[5];
  write_packing(dir + "duplicate.h5", p);
  EXPECT_THROW(read_packing(dir + "duplicate.h5"), FileError);
  p = cartesian_packing({{0.05, 0.05, 0.05}}, 0.01, 0.01);
  p.position[2].z = 0.2;
  write_packing(dir + "outside.h5", p);
  EXPECT_THROW(read_packing(dir + "outside.h5"), FileError);
}
