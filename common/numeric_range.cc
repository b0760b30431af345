#include "common/numeric_range.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "common/errors.h"
#include "common/json_reader.h"

namespace demfem {

void check_numeric_range(const Scene& s) {
  const double d = s.packing.kind == "file"
                       ? 0.1 * std::min({s.specimen.size[0], s.specimen.size[1],
                                         s.specimen.size[2]})  // the file's radii are unread
                       : s.packing.diameter;
  const double E = s.material.E, rho = s.material.density, strain = s.load.strain;
  struct Scale {
    const char* what;
    double value;
  };
  const std::vector<Scale> scales = {
      {"stress E strain (Pa)", E * strain},
      {"bond stiffness E d (N/m)", E * d},
      {"bond force E strain d^2 (N)", E * strain * d * d},
      {"sphere mass density d^3 (kg)", rho * d * d * d},
      {"displacement strain d (m)", strain * d},
      {"time step sqrt(density / E) d (s)", std::sqrt(rho / E) * d},
  };
  for (const Scale& c : scales) {
    // A packing file that gives the box as well: its size, and so d, is known only once read.
    if (!(d > 0) && &c != &scales.front()) continue;
    const double a = std::abs(c.value);
    if (a == 0 && rho == 0) continue;  // no mass (a static solve): mass and time step unused
    if (a >= 1e-150 && a <= 1e150) continue;
    // The input furthest from its usual magnitude is the one to name.
    struct Input {
      const char* key;
      double value, usual;
    };
    const std::vector<Input> inputs = {{"material.E", E, 1e9},
                                       {"material.density", rho > 0 ? rho : 2500, 2500},
                                       {"packing.diameter", d, 0.01},
                                       {"load.strain", strain, 1e-4}};
    const Input* worst = &inputs[0];
    for (const Input& in : inputs)
      if (std::abs(std::log10(in.value / in.usual)) >
          std::abs(std::log10(worst->value / worst->usual)))
        worst = &in;
    std::ostringstream msg;
    msg << format_value(worst->value) << " gives a " << c.what << " of " << c.value << ": numeric "
        << (a < 1e-150 ? "underflow" : "overflow")
        << " (outside [1e-150, 1e150], where doubles and their squares stay exact enough); "
           "this is the range of floating point, not an instability of the method: use other "
           "units";
    throw InputError(worst->key, msg.str());
  }
}

}  // namespace demfem
