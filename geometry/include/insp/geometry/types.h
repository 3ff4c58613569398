// Basic geometric value types shared by every module: ENU world frame, metres.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <limits>
#include <string>

namespace insp::geometry {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

/// Index triple of a triangle into a vertex array, counter-clockwise seen from outside.
using Face = std::array<int, 3>;

inline constexpr double kInfinity = std::numeric_limits<double>::infinity();

/// Axis-aligned box [min, max]. An empty box has min > max in some coordinate.
struct Box {
  Vec3 min = Vec3::Constant(kInfinity);
  Vec3 max = Vec3::Constant(-kInfinity);

  bool IsEmpty() const { return (min.array() > max.array()).any(); }
  Vec3 Size() const { return max - min; }
  Vec3 Centre() const { return 0.5 * (min + max); }
  double Diagonal() const { return IsEmpty() ? 0.0 : Size().norm(); }
  bool Contains(const Vec3& p) const {
    return (p.array() >= min.array()).all() && (p.array() <= max.array()).all();
  }
  void Extend(const Vec3& p) {
    min = min.cwiseMin(p);
    max = max.cwiseMax(p);
  }
  Box Grown(double margin) const {
    return Box{min - Vec3::Constant(margin), max + Vec3::Constant(margin)};
  }
};

/// True when every coordinate is finite (no NaN, no infinity).
inline bool IsFinite(const Vec3& v) { return v.allFinite(); }

/// "[x, y, z]" with enough digits to reproduce the value; for error messages.
std::string ToString(const Vec3& v);

}  // namespace insp::geometry
