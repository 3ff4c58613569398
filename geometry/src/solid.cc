#include "insp/geometry/solid.h"

#include <Eigen/Core>
#include <cmath>
#include <map>
#include <stdexcept>
#include <utility>

#include "insp/geometry/mvee.h"

namespace insp::geometry {
namespace {

// The closest point of triangle (a, b, c) to p, by the Voronoi regions of its vertices, edges
// and face (Ericson, Real-Time Collision Detection, §5.1.5).
Vec3 ClosestPointOnTriangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0.0 && d2 <= 0.0) return a;
  const Vec3 bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0.0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) return a + d1 / (d1 - d3) * ab;
  const Vec3 cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0.0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) return a + d2 / (d2 - d6) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0)
    return b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b);
  const double denom = 1.0 / (va + vb + vc);
  return a + ab * (vb * denom) + ac * (vc * denom);
}

[[noreturn]] void Fail(const std::string& name, const std::string& what) {
  throw std::invalid_argument("solid obstacle '" + name + "': " + what);
}

// Closed, consistently wound, outward: each undirected edge has exactly two faces that use it
// in opposite directions, and the enclosed volume Σ a·(b × c)/6 is positive.
void CheckClosedAndOutward(const std::string& name, const TriangleMesh& mesh) {
  std::map<std::pair<int, int>, int> directed;
  for (int f = 0; f < mesh.num_triangles(); ++f) {
    if (!(mesh.triangle(f).area > 0.0))
      Fail(name, "triangle " + std::to_string(f) + " is degenerate (zero area)");
    const Face& face = mesh.faces()[static_cast<size_t>(f)];
    for (size_t k = 0; k < 3; ++k) {
      if (++directed[{face[k], face[(k + 1) % 3]}] > 1) {
        Fail(name, "the edge from vertex " + std::to_string(face[k]) + " to vertex " +
                       std::to_string(face[(k + 1) % 3]) +
                       " is used in the same direction by two triangles (inconsistent winding "
                       "or a non-manifold edge)");
      }
    }
  }
  for (const auto& [edge, count] : directed) {
    if (!directed.count({edge.second, edge.first})) {
      Fail(name, "the mesh is not closed: the edge from vertex " + std::to_string(edge.first) +
                     " " + ToString(mesh.vertices()[static_cast<size_t>(edge.first)]) +
                     " to vertex " + std::to_string(edge.second) + " " +
                     ToString(mesh.vertices()[static_cast<size_t>(edge.second)]) +
                     " has one triangle");
    }
  }
  double volume = 0.0;
  for (const Triangle& t : mesh.triangles()) volume += t.a.dot(t.b.cross(t.c)) / 6.0;
  if (!(volume > 0.0)) {
    Fail(name, "the mesh encloses volume " + std::to_string(volume) +
                   " m^3: it must be > 0 (faces counter-clockwise seen from outside)");
  }
}

Ellipsoid EnclosingEllipsoid(const std::string& name, const TriangleMesh& mesh) {
  Eigen::MatrixXd points(3, mesh.num_vertices());
  for (int v = 0; v < mesh.num_vertices(); ++v)
    points.col(v) = mesh.vertices()[static_cast<size_t>(v)];
  const MveeResult mvee = MinimumVolumeEnclosingEllipsoid(points);
  if (mvee.termination == MveeResult::Termination::kDegenerate)
    Fail(name, "its vertices are flat: no enclosing ellipsoid has positive volume");
  Ellipsoid e = ToEllipsoid(mvee);
  // The MVEE is scaled to touch its farthest vertex (level 1, not strictly inside); growing
  // every radius puts each vertex at level ≤ 1/(1 + kEnclosingGrowthRelative)² < 1.
  e.radii = e.radii * (1.0 + kEnclosingGrowthRelative) + Vec3::Constant(kEnclosingGrowthAbsolute);
  e.name = name;
  return e;
}

void CheckPose(const SolidPose& pose, const char* what) {
  if (!IsFinite(pose.centre) || !pose.rotation.allFinite())
    throw std::invalid_argument(std::string(what) + ": pose " + ToString(pose.centre) +
                                " is not finite");
}

}  // namespace

TriangleMesh Transformed(const TriangleMesh& mesh, const SolidPose& pose) {
  std::vector<Vec3> vertices;
  vertices.reserve(mesh.vertices().size());
  for (const Vec3& v : mesh.vertices()) vertices.push_back(pose.ToWorld(v));
  return TriangleMesh(std::move(vertices), mesh.faces());
}

TriangleMesh MakeBoxMesh(const Vec3& size, const SolidPose& pose) {
  if (!IsFinite(size) || (size.array() <= 0.0).any())
    throw std::invalid_argument("box: size " + ToString(size) +
                                " must be finite and > 0 in every coordinate");
  CheckPose(pose, "box");
  // Vertex i has the +half coordinate on axis k where bit k of i is set.
  std::vector<Vec3> vertices;
  for (int i = 0; i < 8; ++i) {
    const Vec3 sign(i & 1 ? 1.0 : -1.0, i & 2 ? 1.0 : -1.0, i & 4 ? 1.0 : -1.0);
    vertices.push_back(pose.ToWorld(0.5 * sign.cwiseProduct(size)));
  }
  // Each face's quad counter-clockwise seen from outside: −x, +x, −y, +y, −z, +z.
  const int quads[6][4] = {{0, 4, 6, 2}, {1, 3, 7, 5}, {0, 1, 5, 4},
                           {2, 6, 7, 3}, {0, 2, 3, 1}, {4, 5, 7, 6}};
  std::vector<Face> faces;
  for (const auto& q : quads) {
    faces.push_back({q[0], q[1], q[2]});
    faces.push_back({q[0], q[2], q[3]});
  }
  return TriangleMesh(std::move(vertices), std::move(faces));
}

TriangleMesh MakeCylinderMesh(double radius, double height, const SolidPose& pose, int segments) {
  if (!std::isfinite(radius) || !(radius > 0.0))
    throw std::invalid_argument("cylinder: radius " + std::to_string(radius) +
                                " must be finite and > 0");
  if (!std::isfinite(height) || !(height > 0.0))
    throw std::invalid_argument("cylinder: height " + std::to_string(height) +
                                " must be finite and > 0");
  if (segments < 3)
    throw std::invalid_argument("cylinder: segments " + std::to_string(segments) + " must be >= 3");
  CheckPose(pose, "cylinder");
  const int n = segments;
  // Bottom ring 0 … n−1, top ring n … 2n−1, then the bottom and the top cap centres.
  std::vector<Vec3> vertices;
  for (const double z : {-0.5 * height, 0.5 * height}) {
    for (int k = 0; k < n; ++k) {
      const double angle = 2.0 * M_PI * k / n;
      vertices.push_back(pose.ToWorld(Vec3(radius * std::cos(angle), radius * std::sin(angle), z)));
    }
  }
  const int bottom = 2 * n, top = 2 * n + 1;
  vertices.push_back(pose.ToWorld(Vec3(0.0, 0.0, -0.5 * height)));
  vertices.push_back(pose.ToWorld(Vec3(0.0, 0.0, 0.5 * height)));
  std::vector<Face> faces;
  for (int k = 0; k < n; ++k) {
    const int next = (k + 1) % n;
    // Side quad b_k, b_k+1, t_k+1, t_k: the tangent × z is the outward radial direction.
    faces.push_back({k, next, n + next});
    faces.push_back({k, n + next, n + k});
    faces.push_back({top, n + k, n + next});  // +z
    faces.push_back({bottom, next, k});       // −z
  }
  return TriangleMesh(std::move(vertices), std::move(faces));
}

double SolidObstacle::SurfaceDistance(const Vec3& p) const {
  double best = kInfinity;
  for (const Triangle& t : mesh.triangles())
    best = std::min(best, (ClosestPointOnTriangle(p, t.a, t.b, t.c) - p).norm());
  return best;
}

SolidObstacle MakeSolidObstacle(std::string name, TriangleMesh mesh) {
  if (name.empty()) throw std::invalid_argument("solid obstacle: the name is empty");
  if (mesh.empty()) Fail(name, "the mesh has no triangles");
  CheckClosedAndOutward(name, mesh);
  SolidObstacle solid;
  solid.enclosing = EnclosingEllipsoid(name, mesh);
  solid.name = std::move(name);
  solid.mesh = std::move(mesh);
  return solid;
}

}  // namespace insp::geometry
