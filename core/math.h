#pragma once
// Eigen vocabulary used across voxcam. Units: millimetres and degrees at interfaces, radians inside.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace voxcam {

using Vec2d = Eigen::Vector2d;
using Vec3d = Eigen::Vector3d;
using Vec4d = Eigen::Vector4d;
using Vec3f = Eigen::Vector3f;
using Vec3i = Eigen::Vector3i;
using Mat3d = Eigen::Matrix3d;

constexpr double kPi = std::numbers::pi;
constexpr double kInf = std::numeric_limits<double>::infinity();

inline double degToRad(double d) { return d * kPi / 180.0; }
inline double radToDeg(double r) { return r * 180.0 / kPi; }

// Axis-aligned box; empty() when min > max on any axis (the default).
struct Aabb {
  Vec3d min = Vec3d::Constant(kInf);
  Vec3d max = Vec3d::Constant(-kInf);

  bool empty() const { return (min.array() > max.array()).any(); }
  void extend(const Vec3d& p) {
    min = min.cwiseMin(p);
    max = max.cwiseMax(p);
  }
  void extend(const Aabb& b) {
    if (b.empty()) return;
    extend(b.min);
    extend(b.max);
  }
  Vec3d size() const { return empty() ? Vec3d::Zero() : Vec3d(max - min); }
  Vec3d center() const { return 0.5 * (min + max); }
  bool contains(const Vec3d& p) const {
    return (p.array() >= min.array()).all() && (p.array() <= max.array()).all();
  }
  Aabb grown(double d) const {
    Aabb b = *this;
    b.min.array() -= d;
    b.max.array() += d;
    return b;
  }
};

}  // namespace voxcam
