// Collision-free paths for the drone sphere in a world that learns obstacles: the straight
// segment when the swept sphere clears mesh, obstacles and ground, else a grid A* detour over
// the Lipschitz clearance field, shortcut and verified segment by segment (the planner's tour
// edges use the same machinery). The clearance grid is built once; a learned obstacle updates
// it in place.
#pragma once

#include <memory>
#include <vector>

#include "insp/geometry/world.h"

namespace insp::planner {

using geometry::Vec3;

class PathPlanner {
 public:
  /// `radius`: the swept sphere's radius (drone radius + margin); `cell`: grid spacing (m).
  /// Throws std::invalid_argument for a non-positive radius or cell.
  PathPlanner(geometry::World world, double radius, double cell = 1.0, int threads = 0);
  ~PathPlanner();
  PathPlanner(PathPlanner&&) noexcept;
  PathPlanner& operator=(PathPlanner&&) noexcept;

  /// The world model learns an obstacle (validated; std::invalid_argument otherwise).
  void AddObstacle(const geometry::Ellipsoid& obstacle);
  /// The world model's obstacles become exactly these (all validated first; nothing changes
  /// on std::invalid_argument): a sensed obstacle refitted or merged away is replaced, not
  /// added to. Costs one pass over the grid per obstacle, as AddObstacle.
  void SetObstacles(std::vector<geometry::Ellipsoid> obstacles);
  const geometry::World& world() const;
  double radius() const;

  /// Whether the sphere moved along [a, b] stays clear.
  bool SegmentFree(const Vec3& a, const Vec3& b) const;
  /// Whether every segment of the polyline is free.
  bool PathFree(const std::vector<Vec3>& path) const;
  /// A free polyline from a to b (both ends included), or empty when there is none.
  std::vector<Vec3> Path(const Vec3& a, const Vec3& b) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace insp::planner
