#include "insp/planner/path.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <queue>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "path_internal.h"

namespace insp::planner {
namespace internal {

using geometry::Box;
using geometry::Ellipsoid;
using geometry::World;

// Clearance of a point from the mesh and the known obstacles (negative inside either).
double Clearance(const World& w, const Vec3& p) {
  double c = w.index->ObstacleDistance(p);
  for (const Ellipsoid& e : w.obstacles) c = std::min(c, e.SignedDistance(p));
  return c;
}

// True when a sphere of radius r moved along [a, b] touches neither mesh, obstacles nor ground.
bool SegmentFree(const World& w, const Vec3& a, const Vec3& b, double r) {
  // NodeFree at both ends, the mesh's tests first (a NaN end throws, whatever the other end).
  if (w.index->SphereCollides(a, r) || w.index->SphereCollides(b, r)) return false;
  return std::min(a.z(), b.z()) - r >= w.ground_z && SweepFree(w, a, b, r);
}

bool NodeFree(const World& w, const Vec3& p, double r) {
  return !w.index->SphereCollides(p, r) && p.z() - r >= w.ground_z;
}

bool SweepFree(const World& w, const Vec3& a, const Vec3& b, double r) {
  if (!w.index->SweepClear(a, b, r)) return false;
  for (const Ellipsoid& e : w.obstacles) {
    if (e.SegmentSignedDistance(a, b) <= r) return false;
  }
  return true;
}

double GridNodes(const Box& box, double cell) {
  const Vec3 n = (box.Size() / cell).array().floor() + 1.0;
  return n.x() * n.y() * n.z();
}

void CheckGrid(const Box& box, double cell) {
  const double nodes = GridNodes(box, cell);
  if (nodes <= kMaxGridNodes) return;
  // The cell that makes about the limit: (volume / limit)^(1/3), rounded up to 2 digits.
  const double smallest = std::cbrt(box.Size().prod() / kMaxGridNodes);
  const double scale = std::pow(10.0, std::floor(std::log10(smallest)) - 1);
  std::ostringstream s;
  s << std::setprecision(3) << "cell (" << cell << " m) makes " << nodes
    << " grid nodes over the workspace (" << box.Size().x() << " x " << box.Size().y() << " x "
    << box.Size().z() << " m), above the limit of " << kMaxGridNodes << ": use a cell of at least "
    << std::ceil(smallest / scale) * scale << " m here";
  throw std::invalid_argument(s.str());
}

Grid MakeGrid(const Box& box, double cell) {
  CheckGrid(box, cell);
  Grid g{box.min, cell, 0, 0, 0};
  g.nx = static_cast<int>(std::floor(box.Size().x() / cell)) + 1;
  g.ny = static_cast<int>(std::floor(box.Size().y() / cell)) + 1;
  g.nz = static_cast<int>(std::floor(box.Size().z() / cell)) + 1;
  return g;
}

namespace {

// Calls f(node) for the grid nodes around p: its cell's and the next ones (none for a p more
// than a cell outside the grid, whose grid coordinates are clamped before they become ints).
template <typename F>
void ForEachNodeAround(const Grid& g, const Vec3& p, const F& f) {
  Vec3 q = (p - g.origin) / g.cell;
  if (!q.allFinite()) return;
  const int n[3] = {g.nx, g.ny, g.nz};
  for (int a = 0; a < 3; ++a) q[a] = std::clamp(q[a], -2.0, n[a] + 1.0);
  for (int k = static_cast<int>(std::floor(q.z())) - 1;
       k <= static_cast<int>(std::ceil(q.z())) + 1; ++k) {
    for (int j = static_cast<int>(std::floor(q.y())) - 1;
         j <= static_cast<int>(std::ceil(q.y())) + 1; ++j) {
      for (int i = static_cast<int>(std::floor(q.x())) - 1;
           i <= static_cast<int>(std::ceil(q.x())) + 1; ++i) {
        if (i < 0 || j < 0 || k < 0 || i >= g.nx || j >= g.ny || k >= g.nz) continue;
        f(g.Index(i, j, k));
      }
    }
  }
}

// The grid nodes around p with clearance above `node_r` that a straight segment of radius `r`
// reaches from p.
std::vector<int> NearNodes(const World& w, const Grid& g, const std::vector<float>& clearance,
                           const Vec3& p, double node_r, double r) {
  std::vector<int> out;
  ForEachNodeAround(g, p, [&](int idx) {
    if (clearance[static_cast<size_t>(idx)] > node_r && SegmentFree(w, p, g.Point(idx), r))
      out.push_back(idx);
  });
  return out;
}

// Calls f(v, length) for each of the 26 neighbours v of node u that a step of radius r reaches:
// both nodes clear by r and half the step (the step lies within their clearance balls).
template <typename F>
void ForEachStep(const Grid& g, const std::vector<float>& clearance, int u, double r, const F& f) {
  const int ui = u % g.nx, uj = (u / g.nx) % g.ny, uk = u / (g.nx * g.ny);
  for (int dk = -1; dk <= 1; ++dk) {
    for (int dj = -1; dj <= 1; ++dj) {
      for (int di = -1; di <= 1; ++di) {
        if (!di && !dj && !dk) continue;
        const int i = ui + di, j = uj + dj, k = uk + dk;
        if (i < 0 || j < 0 || k < 0 || i >= g.nx || j >= g.ny || k >= g.nz) continue;
        const int v = g.Index(i, j, k);
        const double len = g.cell * std::sqrt(double(di * di + dj * dj + dk * dk));
        const double need = r + 0.5 * len;
        if (clearance[static_cast<size_t>(u)] < need || clearance[static_cast<size_t>(v)] < need)
          continue;
        f(v, len);
      }
    }
  }
}

}  // namespace

Reach ReachFrom(const World& w, const Grid& g, const std::vector<float>& clearance,
                const Vec3& from, double r, double r_from) {
  Reach reach;
  reach.world = &w;
  reach.grid = &g;
  reach.r = r;
  reach.node.assign(static_cast<size_t>(g.size()), 0);
  std::vector<int> stack = NearNodes(w, g, clearance, from, r, r_from);
  // The grid's outer nodes with room for a step that are not strictly inside the structure's
  // box: the space around the workspace is open there (a home outside the grid, or in a
  // cramped spot, still reaches what is reached from outside). A free point on or beyond a face
  // of that box leaves along the face's normal without meeting the structure; inside it, a
  // workspace that cuts the structure could have an outer node in a pocket.
  const Box structure = w.mesh ? w.mesh->bounding_box() : Box{};
  auto within_structure = [&](const Vec3& p) {
    return !structure.IsEmpty() && (p.array() > structure.min.array()).all() &&
           (p.array() < structure.max.array()).all();
  };
  for (int idx = 0; idx < g.size(); ++idx) {
    const int i = idx % g.nx, j = (idx / g.nx) % g.ny, k = idx / (g.nx * g.ny);
    const bool outer = i == 0 || j == 0 || k == 0 || i == g.nx - 1 || j == g.ny - 1 ||
                       k == g.nz - 1;
    if (outer && clearance[static_cast<size_t>(idx)] >= r + 0.5 * g.cell &&
        !within_structure(g.Point(idx)))
      stack.push_back(idx);
  }
  for (int s : stack) reach.node[static_cast<size_t>(s)] = 1;
  for (char c : reach.node) reach.nodes += c;
  while (!stack.empty()) {
    const int u = stack.back();
    stack.pop_back();
    ForEachStep(g, clearance, u, r, [&](int v, double) {
      if (reach.node[static_cast<size_t>(v)]) return;
      reach.node[static_cast<size_t>(v)] = 1;
      ++reach.nodes;
      stack.push_back(v);
    });
  }
  return reach;
}

bool Reach::Reaches(const Vec3& p, double clearance_p) const {
  const Grid& g = *grid;
  bool within = false;  // a reached node within p's clearance ball: the segment is free
  std::vector<int> near;
  ForEachNodeAround(g, p, [&](int idx) {
    if (within || !node[static_cast<size_t>(idx)]) return;
    if ((g.Point(idx) - p).norm() + r <= clearance_p) {
      within = true;
    } else {
      near.push_back(idx);
    }
  });
  if (within) return true;
  for (int idx : near)
    if (SegmentFree(*world, p, g.Point(idx), r)) return true;
  return false;
}

// A* over the grid nodes with enough clearance, from `a` to `b`; then shortcut. Empty when
// no path exists. Moves between grid nodes need no swept test: clearance is 1-Lipschitz, so
// a move of length L between nodes with clearance >= r + L/2 stays clear.
std::vector<Vec3> Detour(const World& w, const Grid& g, const std::vector<float>& clearance,
                         const Vec3& a, const Vec3& b, double r) {
  const int n = g.size();
  auto near_nodes = [&](const Vec3& p) { return NearNodes(w, g, clearance, p, r, r); };
  const std::vector<int> starts = near_nodes(a), goals = near_nodes(b);
  if (starts.empty() || goals.empty()) return {};
  std::vector<char> is_goal(static_cast<size_t>(n), 0);
  for (int gi : goals) is_goal[static_cast<size_t>(gi)] = 1;
  std::vector<double> cost(static_cast<size_t>(n), geometry::kInfinity);
  std::vector<int> parent(static_cast<size_t>(n), -1);
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> open;
  for (int s : starts) {
    cost[static_cast<size_t>(s)] = (g.Point(s) - a).norm();
    open.push({cost[static_cast<size_t>(s)] + (g.Point(s) - b).norm(), s});
  }
  int reached = -1;
  while (!open.empty()) {
    const double f = open.top().first;
    const int u = open.top().second;  // (a variable, not a binding: the lambda below takes it)
    open.pop();
    const Vec3 pu = g.Point(u);
    if (f > cost[static_cast<size_t>(u)] + (pu - b).norm() + 1e-9) continue;
    if (is_goal[static_cast<size_t>(u)]) {
      reached = u;
      break;
    }
    ForEachStep(g, clearance, u, r, [&](int v, double len) {
      const double c = cost[static_cast<size_t>(u)] + len;
      if (c < cost[static_cast<size_t>(v)]) {
        cost[static_cast<size_t>(v)] = c;
        parent[static_cast<size_t>(v)] = u;
        open.push({c + (g.Point(v) - b).norm(), v});
      }
    });
  }
  if (reached < 0) return {};
  std::vector<Vec3> path = {b};
  for (int v = reached; v >= 0; v = parent[static_cast<size_t>(v)]) path.push_back(g.Point(v));
  path.push_back(a);
  std::reverse(path.begin(), path.end());
  // Shortcut: from each kept point, jump to the farthest point still reachable in a straight line.
  std::vector<Vec3> pulled = {path.front()};
  size_t i = 0;
  while (i + 1 < path.size()) {
    size_t j = path.size() - 1;
    while (j > i + 1 && !SegmentFree(w, path[i], path[j], r)) --j;
    pulled.push_back(path[j]);
    i = j;
  }
  return pulled;
}

double PolylineLength(const std::vector<Vec3>& p) {
  double l = 0.0;
  for (size_t i = 1; i < p.size(); ++i) l += (p[i] - p[i - 1]).norm();
  return l;
}

std::vector<float> ClearanceGrid(const World& world, const Grid& grid, int threads) {
  std::vector<float> clearance(static_cast<size_t>(grid.size()));
  ParallelFor(grid.size(), threads, Clock::time_point::max(), [&](int i) {
    const Vec3 p = grid.Point(i);
    clearance[static_cast<size_t>(i)] =
        static_cast<float>(std::min(Clearance(world, p), p.z() - world.ground_z));
  });
  return clearance;
}

}  // namespace internal

struct PathPlanner::Impl {
  geometry::World world;
  double radius;
  internal::Grid grid;
  std::vector<float> clearance;
  std::vector<float> structure_clearance;  // mesh and ground only: SetObstacles starts here

  void FoldIn(const geometry::Ellipsoid& obstacle) {
    for (int i = 0; i < grid.size(); ++i) {
      float& c = clearance[static_cast<size_t>(i)];
      c = std::min(c, static_cast<float>(obstacle.SignedDistance(grid.Point(i))));
    }
  }
};

PathPlanner::PathPlanner(geometry::World world, double radius, double cell, int threads)
    : impl_(std::make_unique<Impl>()) {
  if (!(radius > 0.0) || !std::isfinite(radius))
    throw std::invalid_argument("path planner radius must be finite and > 0");
  if (!(cell > 0.0) || !std::isfinite(cell))
    throw std::invalid_argument("path planner cell must be finite and > 0");
  if (threads <= 0) threads = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  impl_->world = std::move(world);
  impl_->radius = radius;
  impl_->grid = internal::MakeGrid(impl_->world.workspace, cell);
  std::vector<geometry::Ellipsoid> obstacles = std::exchange(impl_->world.obstacles, {});
  impl_->structure_clearance = internal::ClearanceGrid(impl_->world, impl_->grid, threads);
  impl_->clearance = impl_->structure_clearance;
  impl_->world.obstacles = std::move(obstacles);
  for (const geometry::Ellipsoid& e : impl_->world.obstacles) impl_->FoldIn(e);
}

PathPlanner::~PathPlanner() = default;
PathPlanner::PathPlanner(PathPlanner&&) noexcept = default;
PathPlanner& PathPlanner::operator=(PathPlanner&&) noexcept = default;

void PathPlanner::AddObstacle(const geometry::Ellipsoid& obstacle) {
  obstacle.Validate();
  impl_->world.obstacles.push_back(obstacle);
  impl_->FoldIn(obstacle);
}

void PathPlanner::SetObstacles(std::vector<geometry::Ellipsoid> obstacles) {
  for (const geometry::Ellipsoid& e : obstacles) e.Validate();
  impl_->world.obstacles = std::move(obstacles);
  impl_->clearance = impl_->structure_clearance;
  for (const geometry::Ellipsoid& e : impl_->world.obstacles) impl_->FoldIn(e);
}

const geometry::World& PathPlanner::world() const { return impl_->world; }
double PathPlanner::radius() const { return impl_->radius; }

bool PathPlanner::SegmentFree(const Vec3& a, const Vec3& b) const {
  return internal::SegmentFree(impl_->world, a, b, impl_->radius);
}

bool PathPlanner::PathFree(const std::vector<Vec3>& path) const {
  for (size_t i = 1; i < path.size(); ++i) {
    if (!SegmentFree(path[i - 1], path[i])) return false;
  }
  return true;
}

std::vector<Vec3> PathPlanner::Path(const Vec3& a, const Vec3& b) const {
  if (SegmentFree(a, b)) return {a, b};
  std::vector<Vec3> path =
      internal::Detour(impl_->world, impl_->grid, impl_->clearance, a, b, impl_->radius);
  if (!path.empty() && !PathFree(path)) return {};  // verified segment by segment
  return path;
}

}  // namespace insp::planner
