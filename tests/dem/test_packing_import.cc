// Packings made elsewhere (dem/packing_import.h): each format on a small file written here by
// hand, the box rules, and bad files refused with their line.
#include <gtest/gtest.h>

#include <fstream>
#include <string>

#include "common/errors.h"
#include "dem/io.h"
#include "dem/packing_import.h"

using namespace demfem;
using namespace demfem::dem;

namespace {

std::string write_file(const std::string& name, const std::string& text) {
  const std::string path = testing::TempDir() + name;
  std::ofstream(path) << text;
  return path;
}

// The message of the FileError `f` throws ("" if none).
template <class F>
std::string file_error(F f) {
  try {
    f();
  } catch (const FileError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

// YADE's export.text writes "#format x_y_z_r" and tab-separated %g columns; the box is the
// packing's extent (min x − r to max x + r: the walls of randomDensePack's box).
TEST(PackingImport, YadeExportTextWithExtentBox) {
  const std::string path = write_file("yade.txt",
                                      "#format x_y_z_r\n"
                                      "0.011\t0.012\t0.013\t0.01\n"
                                      "0.031\t0.012\t0.013\t0.01\n"
                                      "0.021\t0.029\t0.033\t0.01\n");
  EXPECT_EQ(detect_packing_format(path), PackingFormat::text);
  const ImportedPacking p = import_packing(path, std::nullopt);
  ASSERT_EQ(p.packing.size(), 3u);
  EXPECT_EQ(p.box_source, "extent");
  // x: 0.001 .. 0.041, y: 0.002 .. 0.039, z: 0.003 .. 0.043
  EXPECT_NEAR(p.packing.box.size.x, 0.040, 1e-15);
  EXPECT_NEAR(p.packing.box.size.y, 0.037, 1e-15);
  EXPECT_NEAR(p.packing.box.size.z, 0.040, 1e-15);
  EXPECT_NEAR(p.packing.position[0].x, 0.010, 1e-15);
  EXPECT_NEAR(p.packing.position[2].z, 0.030, 1e-15);
  EXPECT_DOUBLE_EQ(p.packing.radius[1], 0.01);
}

// With the scene's size the box is centred on the extent: a lattice written with its centres on
// the faces comes back exactly in place.
TEST(PackingImport, SceneBoxIsCentredOnTheExtent) {
  const Packing lattice = cartesian_packing({{0.04, 0.04, 0.06}}, 0.02, 0.02);
  std::string text = "x,y,z,radius\n";
  for (std::size_t s = 0; s < lattice.size(); ++s)
    text += std::to_string(lattice.position[s].x + 5) + "," +
            std::to_string(lattice.position[s].y - 1) + "," +
            std::to_string(lattice.position[s].z) + "," + std::to_string(lattice.radius[s]) + "\n";
  const std::string path = write_file("lattice.csv", text);
  const ImportedPacking p = import_packing(path, Vec3{0.04, 0.04, 0.06});
  EXPECT_EQ(p.box_source, "scene");
  ASSERT_EQ(p.packing.size(), lattice.size());
  for (std::size_t s = 0; s < lattice.size(); ++s)
    for (int k = 0; k < 3; ++k)
      EXPECT_NEAR(p.packing.position[s][k], lattice.position[s][k], 1e-12);
  EXPECT_NEAR(p.shift.x, -5.0, 1e-12);
  EXPECT_NEAR(p.shift.y, 1.0, 1e-12);
}

// A LIGGGHTS-style dump, two snapshots, atoms out of order, diameters: the last snapshot, ordered
// by id, in the box of its BOX BOUNDS (shifted to the origin).
TEST(PackingImport, LammpsDumpLastSnapshotByIdInItsBox) {
  const std::string path = write_file("dump.liggghts",
                                      "ITEM: TIMESTEP\n0\n"
                                      "ITEM: NUMBER OF ATOMS\n1\n"
                                      "ITEM: BOX BOUNDS ff ff ff\n"
                                      "0 1\n0 1\n0 1\n"
                                      "ITEM: ATOMS id type x y z diameter\n"
                                      "1 1 0.5 0.5 0.5 0.1\n"
                                      "ITEM: TIMESTEP\n1000\n"
                                      "ITEM: NUMBER OF ATOMS\n2\n"
                                      "ITEM: BOX BOUNDS ff ff ff\n"
                                      "-0.05 0.05\n-0.05 0.05\n0.0 0.2\n"
                                      "ITEM: ATOMS id type x y z vx vy vz diameter\n"
                                      "7 1 0.01 0.0 0.15 0 0 0 0.02\n"
                                      "3 1 -0.01 0.0 0.05 0 0 0 0.04\n");
  EXPECT_EQ(detect_packing_format(path), PackingFormat::lammps);
  const ImportedPacking p = import_packing(path, std::nullopt);
  EXPECT_EQ(p.box_source, "file");
  ASSERT_EQ(p.packing.size(), 2u);
  EXPECT_NEAR(p.packing.box.size.x, 0.1, 1e-15);
  EXPECT_NEAR(p.packing.box.size.z, 0.2, 1e-15);
  EXPECT_NEAR(p.packing.position[0].x, 0.04, 1e-15);  // id 3 first
  EXPECT_DOUBLE_EQ(p.packing.radius[0], 0.02);
  EXPECT_NEAR(p.packing.position[1].z, 0.15, 1e-15);
  // The file's box and a different scene box: refused, naming specimen.size.
  EXPECT_THROW(import_packing(path, Vec3{0.1, 0.1, 0.3}), InputError);
  EXPECT_NO_THROW(import_packing(path, Vec3{0.1, 0.1, 0.2}));
}

TEST(PackingImport, LammpsScaledCoordinatesAndRadius) {
  const std::string path = write_file("dump.lammps",
                                      "ITEM: TIMESTEP\n5\nITEM: NUMBER OF ATOMS\n1\n"
                                      "ITEM: BOX BOUNDS pp pp pp\n0 2\n0 4\n0 8\n"
                                      "ITEM: ATOMS id type xs ys zs radius\n"
                                      "1 1 0.5 0.25 0.125 0.3\n");
  const ImportedPacking p = import_packing(path, std::nullopt);
  EXPECT_NEAR(p.packing.position[0].x, 1.0, 1e-15);
  EXPECT_NEAR(p.packing.position[0].y, 1.0, 1e-15);
  EXPECT_NEAR(p.packing.position[0].z, 1.0, 1e-15);
  EXPECT_DOUBLE_EQ(p.packing.radius[0], 0.3);
}

TEST(PackingImport, HdfFileIsDetectedByItsSignatureNotItsName) {
  const Packing lattice = staggered_packing({{0.04, 0.04, 0.04}}, 0.02, 0.02);
  const std::string path = testing::TempDir() + "packing_named.txt";
  write_packing(path, lattice);
  EXPECT_EQ(detect_packing_format(path), PackingFormat::hdf5);
  const ImportedPacking p = import_packing(path, std::nullopt);
  EXPECT_EQ(p.packing.size(), lattice.size());
  EXPECT_EQ(p.box_source, "file");
}

TEST(PackingImport, BadFilesNameTheirLine) {
  const auto bad = [](const std::string& name, const std::string& text) {
    const std::string path = write_file(name, text);
    return file_error([&] { import_packing(path, std::nullopt); });
  };
  EXPECT_NE(bad("bad1.txt", "#format x_y_z_r\n0 0 0 0.1\n1 1 1\n").find("bad1.txt:3:"),
            std::string::npos);
  EXPECT_NE(bad("bad2.txt", "0 0 0 0.1\n\n0.5 nan 0 0.1\n").find("bad2.txt:3:"), std::string::npos);
  EXPECT_NE(bad("bad3.txt", "0 0 0 0.1\n0.5 0.5 0.5 -0.1\n").find("bad3.txt:2:"),
            std::string::npos);
  EXPECT_NE(bad("bad4.txt", "0 0 0 0.1\n0.3 0 0 0.1\n0 0 0 0.1\n").find("bad4.txt:3: same centre"),
            std::string::npos);
  EXPECT_NE(bad("bad5.txt", "#format x_y_z_w\n0 0 0 0.1\n").find("bad5.txt:1:"), std::string::npos);
  EXPECT_NE(bad("bad6.csv", "a,b,c\n0,0,0\n").find("bad6.csv:1:"), std::string::npos);
  EXPECT_NE(bad("bad7.dump",
                "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n3\nITEM: BOX BOUNDS pp pp pp\n"
                "0 1\n0 1\n0 1\nITEM: ATOMS id x y z radius\n1 0.5 0.5 0.5 0.1\n")
                .find("bad7.dump:11:"),
            std::string::npos);
  EXPECT_NE(bad("bad8.dump",
                "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS pp pp pp\n"
                "0 1\n0 1\n0 1\nITEM: ATOMS id x y z radius\n1 1.5 0.5 0.5 0.1\n")
                .find("bad8.dump:10: centre"),
            std::string::npos);
  EXPECT_NE(bad("bad9.txt", "# only a comment\n").find("no spheres"), std::string::npos);
}
