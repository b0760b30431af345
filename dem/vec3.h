// Small fixed-size vector and symmetric tensor types for the DEM kernels.
// Plain aggregates so that arrays of them are contiguous and trivially copyable.
#pragma once

#include <array>
#include <cmath>
#include <vector>

namespace demfem {

struct Vec3 {
  double x = 0, y = 0, z = 0;
  double& operator[](int k) { return k == 0 ? x : (k == 1 ? y : z); }
  double operator[](int k) const { return k == 0 ? x : (k == 1 ? y : z); }
};

inline Vec3 operator+(Vec3 a, Vec3 b) {
  return {a.x + b.x, a.y + b.y, a.z + b.z};
}
inline Vec3 operator-(Vec3 a, Vec3 b) {
  return {a.x - b.x, a.y - b.y, a.z - b.z};
}
inline Vec3 operator-(Vec3 a) {
  return {-a.x, -a.y, -a.z};
}
inline Vec3 operator*(double s, Vec3 a) {
  return {s * a.x, s * a.y, s * a.z};
}
inline Vec3 operator*(Vec3 a, double s) {
  return {s * a.x, s * a.y, s * a.z};
}
inline Vec3& operator+=(Vec3& a, Vec3 b) {
  a.x += b.x;
  a.y += b.y;
  a.z += b.z;
  return a;
}
inline Vec3& operator-=(Vec3& a, Vec3 b) {
  a.x -= b.x;
  a.y -= b.y;
  a.z -= b.z;
  return a;
}
inline double dot(Vec3 a, Vec3 b) {
  return a.x * b.x + a.y * b.y + a.z * b.z;
}
inline Vec3 cross(Vec3 a, Vec3 b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline double norm(Vec3 a) {
  return std::sqrt(dot(a, a));
}

// A field of vectors as the HDF5 files store it, (N, 3) doubles row-major, and back.
inline std::vector<double> flatten(const std::vector<Vec3>& v) {
  std::vector<double> out;
  out.reserve(3 * v.size());
  for (const Vec3& x : v) out.insert(out.end(), {x.x, x.y, x.z});
  return out;
}
inline std::vector<Vec3> unflatten_vectors(const std::vector<double>& d) {
  std::vector<Vec3> out(d.size() / 3);
  for (std::size_t i = 0; i < out.size(); ++i) out[i] = {d[3 * i], d[3 * i + 1], d[3 * i + 2]};
  return out;
}

// Symmetric 3x3 tensor stored as xx, yy, zz, yz, xz, xy (Voigt order).
struct SymTensor {
  double xx = 0, yy = 0, zz = 0, yz = 0, xz = 0, xy = 0;
  double trace() const { return xx + yy + zz; }
};

inline SymTensor operator+(const SymTensor& a, const SymTensor& b) {
  return {a.xx + b.xx, a.yy + b.yy, a.zz + b.zz, a.yz + b.yz, a.xz + b.xz, a.xy + b.xy};
}
inline SymTensor operator*(double s, const SymTensor& a) {
  return {s * a.xx, s * a.yy, s * a.zz, s * a.yz, s * a.xz, s * a.xy};
}
inline SymTensor& operator+=(SymTensor& a, const SymTensor& b) {
  a.xx += b.xx;
  a.yy += b.yy;
  a.zz += b.zz;
  a.yz += b.yz;
  a.xz += b.xz;
  a.xy += b.xy;
  return a;
}
inline Vec3 operator*(const SymTensor& s, Vec3 v) {
  return {s.xx * v.x + s.xy * v.y + s.xz * v.z, s.xy * v.x + s.yy * v.y + s.yz * v.z,
          s.xz * v.x + s.yz * v.y + s.zz * v.z};
}
// sym(a ⊗ b) = (a bᵀ + b aᵀ) / 2
inline SymTensor symmetric_outer(Vec3 a, Vec3 b) {
  return {a.x * b.x,
          a.y * b.y,
          a.z * b.z,
          0.5 * (a.y * b.z + a.z * b.y),
          0.5 * (a.x * b.z + a.z * b.x),
          0.5 * (a.x * b.y + a.y * b.x)};
}

}  // namespace demfem
