// libFuzzer target: the packing reader's validation. The input bytes choose the *contents* of a
// well-formed HDF5 packing (sphere count, dataset shapes, coordinates and radii including NaN,
// infinities and huge values, box, seed, kind), which is written and read back. It must be read
// or refused with FileError; anything else is a finding. Raw-byte fuzzing of the file itself
// (fuzz_packing_bytes) mostly exercises the HDF5 library's own parser; see docs/reliability.md.
// A packing the reader accepts then goes through the bond finder, whose neighbour grid is sized
// by box / radius: the bytes also choose one scale for every value (10^-320 .. 10^308), so that
// tiny and huge radii, denormal and huge boxes are explored together, not only one value at a time.
#include <fuzzer/FuzzedDataProvider.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "common/errors.h"
#include "common/h5file.h"
#include "dem/bonds.h"
#include "dem/io.h"

namespace {

double scale = 1;

double value(FuzzedDataProvider& in) {
  static const double special[] = {std::numeric_limits<double>::quiet_NaN(),
                                   std::numeric_limits<double>::infinity(),
                                   -std::numeric_limits<double>::infinity(),
                                   0.0,
                                   -0.0,
                                   1e-300,
                                   -1.0,
                                   1e300,
                                   18446744073709551616.0,
                                   0.01,
                                   4.9e-324,
                                   1e-310,
                                   2.2250738585072014e-308,
                                   1.7976931348623157e308};
  if (in.ConsumeBool()) return special[in.ConsumeIntegralInRange<int>(0, 13)];
  return scale * in.ConsumeFloatingPointInRange<double>(-1.0, 1.0);
}

std::vector<double> values(FuzzedDataProvider& in, std::size_t n) {
  std::vector<double> v(n);
  for (double& x : v) x = value(in);
  return v;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string path = "/tmp/demfem-fuzz-packing-" + std::to_string(::getpid()) + ".h5";
  FuzzedDataProvider in(data, size);
  scale = in.ConsumeBool() ? std::pow(10.0, in.ConsumeIntegralInRange<int>(-320, 308)) : 1.0;
  const std::size_t n = in.ConsumeIntegralInRange<std::size_t>(0, 40);
  const std::size_t columns = in.ConsumeIntegralInRange<std::size_t>(1, 4);
  const std::size_t radii = in.ConsumeBool() ? n : in.ConsumeIntegralInRange<std::size_t>(0, 41);
  const std::size_t box_values =
      in.ConsumeBool() ? 3 : in.ConsumeIntegralInRange<std::size_t>(0, 5);
  try {
    demfem::h5::File f(path, demfem::h5::File::Mode::create_truncate);
    if (in.ConsumeIntegral<std::uint8_t>() != 0)
      f.write("/spheres/position", values(in, n * columns), {n, columns});
    if (in.ConsumeIntegral<std::uint8_t>() != 0)
      f.write("/spheres/radius", values(in, radii), {radii});
    if (in.ConsumeIntegral<std::uint8_t>() != 0)
      f.write_attribute("/", "box", values(in, box_values));
    if (in.ConsumeBool())
      f.write_attribute("/", "seed", values(in, in.ConsumeIntegralInRange(0, 2)));
    if (in.ConsumeBool()) f.write_attribute("/", "kind", in.ConsumeRandomLengthString(16));
  } catch (const demfem::h5::Error&) {
    return 0;  // a layout the writer refuses (e.g. empty attributes) is not a reader input
  }
  try {
    const demfem::dem::Packing p = demfem::dem::read_packing(path);
    const double tolerance = in.ConsumeBool() ? value(in) : 1e-6;
    const demfem::dem::BondList bonds = demfem::dem::find_bonds(p, std::abs(tolerance));
    demfem::dem::coordination(bonds, p.size());
  } catch (const demfem::FileError&) {
  }
  return 0;
}
