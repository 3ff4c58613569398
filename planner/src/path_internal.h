// Free-space geometry shared by the planner and the path planner: clearance, the swept-sphere
// segment test, the clearance grid and grid A* detours (internal: not part of the API).
#pragma once

#include <atomic>
#include <chrono>
#include <exception>
#include <system_error>
#include <thread>
#include <vector>

#include "insp/geometry/world.h"
#include "insp/planner/planner.h"

namespace insp::planner::internal {

using Clock = std::chrono::steady_clock;
using geometry::Vec3;

// Runs f(i) for i in [0, n) on `threads` threads; stops handing out work after `deadline`.
// The first exception f throws stops the handing out and is thrown again once every thread is
// joined (a worker's exception would otherwise end the process). Fewer threads than asked for
// run it when no more can be started.
template <typename F>
bool ParallelFor(int n, int threads, Clock::time_point deadline, const F& f) {
  std::atomic<int> next{0};
  std::atomic<bool> late{false};
  std::atomic<bool> failed{false};
  std::exception_ptr error;
  auto work = [&] {
    for (int i; !failed && (i = next.fetch_add(1)) < n;) {
      if (Clock::now() > deadline) {
        late = true;
        return;
      }
      try {
        f(i);
      } catch (...) {
        if (!failed.exchange(true)) error = std::current_exception();
        return;
      }
    }
  };
  std::vector<std::thread> pool;
  pool.reserve(static_cast<size_t>(threads > 1 ? threads - 1 : 0));  // no growth between starts
  try {
    for (int t = 1; t < threads; ++t) pool.emplace_back(work);
  } catch (const std::system_error&) {
    // No thread to be had (a process or user limit): those started and this one do the work.
  }
  work();
  for (std::thread& t : pool) t.join();
  if (error) std::rethrow_exception(error);
  return !late;
}

// Clearance of a point from the mesh and the known obstacles (negative inside either).
double Clearance(const geometry::World& w, const Vec3& p);

// True when a sphere of radius r moved along [a, b] touches neither mesh, obstacles nor ground:
// NodeFree at both ends and SweepFree between them.
bool SegmentFree(const geometry::World& w, const Vec3& a, const Vec3& b, double r);
// A sphere of radius r at p touches neither the mesh nor the ground.
bool NodeFree(const geometry::World& w, const Vec3& p, double r);
// For ends that are NodeFree: the sphere swept between them touches neither the mesh nor an
// obstacle (the ground is below both ends, so below the segment).
bool SweepFree(const geometry::World& w, const Vec3& a, const Vec3& b, double r);

struct Grid {
  Vec3 origin;
  double cell;
  int nx, ny, nz;
  int Index(int i, int j, int k) const { return (k * ny + j) * nx + i; }
  Vec3 Point(int idx) const {
    const int i = idx % nx, j = (idx / nx) % ny, k = idx / (nx * ny);
    return origin + cell * Vec3(i, j, k);
  }
  int size() const { return nx * ny * nz; }
};

// Nodes of the grid over `box` at `cell` (a double: a tiny cell overflows int).
double GridNodes(const geometry::Box& box, double cell);
// Throws std::invalid_argument naming `cell` when the grid would pass kMaxGridNodes.
void CheckGrid(const geometry::Box& box, double cell);
// The grid over `box`; CheckGrid first.
Grid MakeGrid(const geometry::Box& box, double cell);

// Per grid node: min(clearance, height above the ground).
std::vector<float> ClearanceGrid(const geometry::World& world, const Grid& grid, int threads);

// The grid nodes a drone reaches from a point: those Detour's A* reaches (steps of radius r
// between nodes clear by r and half the step) from the nodes around the point that a segment
// of radius r_from reaches, and from the grid's outer nodes with room for a step (the space
// around the workspace is open).
struct Reach {
  const geometry::World* world = nullptr;
  const Grid* grid = nullptr;
  double r = 0.0;
  std::vector<char> node;  // per grid node
  int nodes = 0;           // reached
  // Whether a reached node around p (clearance_p: p's clearance from the structure, the
  // obstacles and the ground) is a free segment of radius r away.
  bool Reaches(const Vec3& p, double clearance_p) const;
};
Reach ReachFrom(const geometry::World& w, const Grid& g, const std::vector<float>& clearance,
                const Vec3& from, double r, double r_from);

// A* over the grid nodes with enough clearance, from `a` to `b`; then shortcut. Empty when
// no path exists.
std::vector<Vec3> Detour(const geometry::World& w, const Grid& g,
                         const std::vector<float>& clearance, const Vec3& a, const Vec3& b,
                         double r);

double PolylineLength(const std::vector<Vec3>& p);

}  // namespace insp::planner::internal
