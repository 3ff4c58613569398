// A statue-like scan for the planner benchmark: a 37 m figure with outstretched arms on a
// pedestal (the shape of FC-Planner's Christ the Redeemer scene, made here from primitives),
// sampled as a laser scan would — points on the union's outer surface only (a point of one part
// on or inside another is dropped, as is the pedestal's underside on the ground), about `spacing`
// apart — and written as an ascii PCD.
#pragma once

#include <cmath>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "insp/geometry/types.h"

namespace insp::bench {

using geometry::Vec3;

struct StatuePart {
  // kind 0: box [lo, hi]; 1: vertical cylinder (centre c, radius r, z lo..hi); 2: sphere (c, r);
  // 3: cylinder along x (centre c (y, z), radius r, x lo..hi).
  int kind;
  Vec3 a, b;
  double r;
  bool Inside(const Vec3& p, double eps) const {
    switch (kind) {
      case 0:
        return (p.array() > a.array() + eps).all() && (p.array() < b.array() - eps).all();
      case 1:
        return p.z() > a.z() + eps && p.z() < b.z() - eps &&
               std::hypot(p.x() - a.x(), p.y() - a.y()) < r - eps;
      case 2:
        return (p - a).norm() < r - eps;
      default:
        return p.x() > a.x() + eps && p.x() < b.x() - eps &&
               std::hypot(p.y() - a.y(), p.z() - a.z()) < r - eps;
    }
  }
  double Area() const {
    const Vec3 s = b - a;
    switch (kind) {
      case 0:
        return 2 * (s.x() * s.y() + s.y() * s.z() + s.z() * s.x());
      case 1:
        return 2 * M_PI * r * s.z() + 2 * M_PI * r * r;
      case 2:
        return 4 * M_PI * r * r;
      default:
        return 2 * M_PI * r * s.x() + 2 * M_PI * r * r;
    }
  }
  Vec3 Sample(std::mt19937& rng) const {
    std::uniform_real_distribution<double> u(0.0, 1.0);
    const Vec3 s = b - a;
    switch (kind) {
      case 0: {
        const double xy = s.x() * s.y(), yz = s.y() * s.z(), zx = s.z() * s.x();
        const double pick = u(rng) * (xy + yz + zx);
        const double side = u(rng) < 0.5 ? 0.0 : 1.0;
        if (pick < xy) return a + Vec3(u(rng) * s.x(), u(rng) * s.y(), side * s.z());
        if (pick < xy + yz) return a + Vec3(side * s.x(), u(rng) * s.y(), u(rng) * s.z());
        return a + Vec3(u(rng) * s.x(), side * s.y(), u(rng) * s.z());
      }
      case 1:
      case 3: {
        const double length = kind == 1 ? s.z() : s.x();
        const double side = 2 * M_PI * r * length, caps = 2 * M_PI * r * r;
        const double t = 2 * M_PI * u(rng);
        double along, rad = r;
        if (u(rng) * (side + caps) < side) {
          along = u(rng) * length;
        } else {
          along = u(rng) < 0.5 ? 0.0 : length;
          rad = r * std::sqrt(u(rng));
        }
        if (kind == 1)
          return Vec3(a.x() + rad * std::cos(t), a.y() + rad * std::sin(t), a.z() + along);
        return Vec3(a.x() + along, a.y() + rad * std::cos(t), a.z() + rad * std::sin(t));
      }
      default: {
        const double z = 2 * u(rng) - 1, t = 2 * M_PI * u(rng), q = std::sqrt(1 - z * z);
        return a + r * Vec3(q * std::cos(t), q * std::sin(t), z);
      }
    }
  }
};

inline std::vector<StatuePart> StatueParts() {
  return {{0, Vec3(-4, -4, 0), Vec3(4, 4, 8), 0},            // pedestal
          {1, Vec3(0, 0, 8), Vec3(0, 0, 30), 2.4},           // robe and body
          {3, Vec3(-14, 0, 26.5), Vec3(14, 0, 0), 1.1},      // outstretched arms
          {1, Vec3(0, 0, 30), Vec3(0, 0, 32), 0.9},          // neck
          {2, Vec3(0, 0, 34), Vec3::Zero(), 2.2},            // head
          {0, Vec3(-3.2, -3.2, 8), Vec3(3.2, 3.2, 10), 0}};  // the robe's hem
}

/// Writes the scan (points about `spacing` m apart, each moved by N(0, noise) along a random
/// direction) to `path`; returns the points written.
inline std::vector<Vec3> WriteStatueScan(const std::string& path, double spacing, double noise,
                                         unsigned seed = 1) {
  const std::vector<StatuePart> parts = StatueParts();
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  std::vector<Vec3> points;
  for (size_t i = 0; i < parts.size(); ++i) {
    const int count = static_cast<int>(parts[i].Area() / (spacing * spacing));
    for (int k = 0; k < count; ++k) {
      const Vec3 p = parts[i].Sample(rng);
      bool hidden = p.z() < 1e-6;  // the pedestal's underside stands on the ground

      for (size_t j = 0; j < parts.size() && !hidden; ++j)
        hidden = j != i && parts[j].Inside(p, -1e-6);  // on or in another part
      if (hidden) continue;
      points.push_back(p + noise * Vec3(n(rng), n(rng), n(rng)));
    }
  }
  std::ofstream out(path);
  out << "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH " << points.size()
      << "\nHEIGHT 1\nPOINTS " << points.size() << "\nDATA ascii\n";
  out.precision(9);
  for (const Vec3& p : points) out << p.x() << " " << p.y() << " " << p.z() << "\n";
  return points;
}

}  // namespace insp::bench
