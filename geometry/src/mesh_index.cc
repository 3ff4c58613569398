// CGAL AABB tree and FCL BVH behind MeshIndex (one heavy translation unit).
#include "insp/geometry/mesh_index.h"

#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <fcl/geometry/bvh/BVH_model.h>
#include <fcl/geometry/shape/capsule.h>
#include <fcl/narrowphase/collision.h>
#include <fcl/narrowphase/distance.h>
#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <optional>
#include <stdexcept>

namespace insp::geometry {
namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = Kernel::Point_3;
using CgalTriangle = Kernel::Triangle_3;
using TriangleIterator = std::vector<CgalTriangle>::const_iterator;
using Primitive = CGAL::AABB_triangle_primitive<Kernel, TriangleIterator>;
using Tree = CGAL::AABB_tree<CGAL::AABB_traits<Kernel, Primitive>>;
using Bvh = fcl::BVHModel<fcl::OBBRSSd>;

Point ToPoint(const Vec3& v) { return Point(v.x(), v.y(), v.z()); }
Vec3 ToVec(const Point& p) { return Vec3(p.x(), p.y(), p.z()); }

}  // namespace

class MeshIndex::Impl {
 public:
  // `in_closed[t]`: triangle t belongs to a closed component.
  Impl(const TriangleMesh& mesh, const std::vector<bool>& in_closed) {
    // The triangles of closed components first, so that they also get a tree of their own
    // (the inside test of a point whose nearest triangle is in an open component).
    for (int t = 0; t < mesh.num_triangles(); ++t) {
      if (in_closed[static_cast<size_t>(t)]) order_.push_back(t);
    }
    const size_t num_closed = order_.size();
    for (int t = 0; t < mesh.num_triangles(); ++t) {
      if (!in_closed[static_cast<size_t>(t)]) order_.push_back(t);
    }
    triangles_.reserve(order_.size());
    for (int t : order_) {
      const Triangle& tri = mesh.triangle(t);
      triangles_.emplace_back(ToPoint(tri.a), ToPoint(tri.b), ToPoint(tri.c));
    }
    tree_.insert(triangles_.cbegin(), triangles_.cend());
    tree_.build();
    tree_.accelerate_distance_queries();  // build the search tree now: queries stay const
    if (num_closed > 0 && num_closed < triangles_.size()) {
      closed_tree_.emplace();
      closed_tree_->insert(triangles_.cbegin(),
                           triangles_.cbegin() + static_cast<long>(num_closed));
      closed_tree_->build();
      closed_tree_->accelerate_distance_queries();
    }
    BuildPseudoNormals(mesh);
    BuildBvh(mesh);
  }

  int Id(TriangleIterator it) const {
    return order_[static_cast<size_t>(it - triangles_.cbegin())];
  }

  // The point of `tree` nearest to p, with the feature of its triangle it lies on.
  ClosestPoint Nearest(const TriangleMesh& mesh, const Tree& tree, const Vec3& p) const {
    const auto [point, id] = tree.closest_point_and_primitive(ToPoint(p));
    const Vec3 c = ToVec(point);
    ClosestPoint out{c, Id(id), (c - p).norm()};
    const Triangle& t = mesh.triangle(out.triangle);
    Location where = Locate(t, c);
    // On an edge or a vertex but straight in front of the face (its neighbours coplanar, or p
    // on the border of the face's region): the distance is the plane's there.
    if (where.feature != ClosestFeature::kFace && out.distance > 0.0 &&
        std::abs((p - c).dot(t.normal)) >= (1.0 - 1e-9) * out.distance) {
      where.feature = ClosestFeature::kFace;
    }
    out.feature = where.feature;
    if (where.feature == ClosestFeature::kEdge) {
      const std::array<const Vec3*, 3> corner = {&t.a, &t.b, &t.c};
      out.edge_direction =
          (*corner[static_cast<size_t>((where.k + 1) % 3)] - *corner[static_cast<size_t>(where.k)])
              .normalized();
    }
    return out;
  }

  void BuildPseudoNormals(const TriangleMesh& mesh) {
    // Angle-weighted vertex normals and edge normals (sum of the adjacent face normals):
    // the sign of (p − c)·N at the closest feature is the inside/outside answer
    // (Bærentzen & Aanæs 2005).
    vertex_normals_.assign(static_cast<size_t>(mesh.num_vertices()), Vec3::Zero());
    std::map<std::pair<int, int>, Vec3> edge_sum;
    for (int f = 0; f < mesh.num_triangles(); ++f) {
      const Face& face = mesh.faces()[static_cast<size_t>(f)];
      const Vec3& n = mesh.triangle(f).normal;
      for (int k = 0; k < 3; ++k) {
        const int v = face[static_cast<size_t>(k)];
        const Vec3& p = mesh.vertices()[static_cast<size_t>(v)];
        const Vec3 e1 =
            (mesh.vertices()[static_cast<size_t>(face[static_cast<size_t>((k + 1) % 3)])] - p)
                .normalized();
        const Vec3 e2 =
            (mesh.vertices()[static_cast<size_t>(face[static_cast<size_t>((k + 2) % 3)])] - p)
                .normalized();
        const double angle = std::acos(std::clamp(e1.dot(e2), -1.0, 1.0));
        vertex_normals_[static_cast<size_t>(v)] += angle * n;
        int a = v, b = face[static_cast<size_t>((k + 1) % 3)];
        if (a > b) std::swap(a, b);
        edge_sum.try_emplace({a, b}, Vec3::Zero()).first->second += n;
      }
    }
    edge_normals_.resize(static_cast<size_t>(mesh.num_triangles()));
    for (int f = 0; f < mesh.num_triangles(); ++f) {
      const Face& face = mesh.faces()[static_cast<size_t>(f)];
      for (int k = 0; k < 3; ++k) {
        int a = face[static_cast<size_t>(k)], b = face[static_cast<size_t>((k + 1) % 3)];
        if (a > b) std::swap(a, b);
        edge_normals_[static_cast<size_t>(f)][static_cast<size_t>(k)] = edge_sum.at({a, b});
      }
    }
  }

  void BuildBvh(const TriangleMesh& mesh) {
    bvh_ = std::make_shared<Bvh>();
    std::vector<fcl::Vector3d> points(mesh.vertices().begin(), mesh.vertices().end());
    std::vector<fcl::Triangle> faces;
    faces.reserve(mesh.faces().size());
    for (const Face& f : mesh.faces()) {
      faces.emplace_back(static_cast<size_t>(f[0]), static_cast<size_t>(f[1]),
                         static_cast<size_t>(f[2]));
    }
    bvh_->beginModel(static_cast<int>(faces.size()), static_cast<int>(points.size()));
    bvh_->addSubModel(points, faces);
    bvh_->endModel();
    bvh_->computeLocalAABB();
    mesh_object_ = std::make_unique<fcl::CollisionObjectd>(bvh_);
    mesh_object_->computeAABB();
  }

  // Where on triangle f the point c (on f) lies: k is the vertex, or the edge from vertex k to
  // vertex k + 1.
  struct Location {
    ClosestFeature feature;
    int k;
  };
  static Location Locate(const Triangle& t, const Vec3& c) {
    // Barycentric coordinates of c.
    const Vec3 v0 = t.b - t.a, v1 = t.c - t.a, v2 = c - t.a;
    const double d00 = v0.dot(v0), d01 = v0.dot(v1), d11 = v1.dot(v1);
    const double d20 = v2.dot(v0), d21 = v2.dot(v1);
    const double denom = d00 * d11 - d01 * d01;
    const double v = (d11 * d20 - d01 * d21) / denom;
    const double w = (d00 * d21 - d01 * d20) / denom;
    const double u = 1.0 - v - w;
    constexpr double kEps = 1e-7;
    const std::array<double, 3> bary = {u, v, w};
    int zeros = 0;
    for (double b : bary) zeros += b < kEps ? 1 : 0;
    if (zeros >= 2) {  // at a vertex: the one whose coordinate is large
      return {ClosestFeature::kVertex,
              static_cast<int>(std::max_element(bary.begin(), bary.end()) - bary.begin())};
    }
    if (zeros == 1) {  // on the edge opposite the vertex whose coordinate vanished
      const int k = static_cast<int>(std::min_element(bary.begin(), bary.end()) - bary.begin());
      return {ClosestFeature::kEdge, (k + 1) % 3};
    }
    return {ClosestFeature::kFace, 0};
  }

  // Pseudo-normal of the feature of triangle f at `where`.
  Vec3 PseudoNormal(const TriangleMesh& mesh, int f, const Location& where) const {
    const Face& face = mesh.faces()[static_cast<size_t>(f)];
    switch (where.feature) {
      case ClosestFeature::kVertex:
        return vertex_normals_[static_cast<size_t>(face[static_cast<size_t>(where.k)])];
      case ClosestFeature::kEdge:
        return edge_normals_[static_cast<size_t>(f)][static_cast<size_t>(where.k)];
      case ClosestFeature::kFace:
        break;
    }
    return mesh.triangle(f).normal;
  }

  std::vector<int> order_;               // triangles_[i] is mesh triangle order_[i]
  std::vector<CgalTriangle> triangles_;  // closed components' triangles first
  Tree tree_;                            // every triangle
  std::optional<Tree> closed_tree_;      // those of closed components, when some are open
  std::vector<Vec3> vertex_normals_;
  std::vector<std::array<Vec3, 3>> edge_normals_;
  std::shared_ptr<Bvh> bvh_;
  std::unique_ptr<fcl::CollisionObjectd> mesh_object_;
};

namespace {

int FindRoot(std::vector<int>& parent, int v) {
  while (parent[static_cast<size_t>(v)] != v) {
    parent[static_cast<size_t>(v)] = parent[static_cast<size_t>(parent[static_cast<size_t>(v)])];
    v = parent[static_cast<size_t>(v)];
  }
  return v;
}

}  // namespace

bool IsDegenerate(const Triangle& t) {
  return !(t.area > 0.0) || CGAL::collinear(ToPoint(t.a), ToPoint(t.b), ToPoint(t.c));
}

MeshIndex::MeshIndex(std::shared_ptr<const TriangleMesh> mesh) : mesh_(std::move(mesh)) {
  if (!mesh_ || mesh_->empty()) throw std::invalid_argument("MeshIndex: the mesh has no triangles");
  for (int f = 0; f < mesh_->num_triangles(); ++f) {
    if (IsDegenerate(mesh_->triangle(f))) {
      throw std::invalid_argument("MeshIndex: triangle " + std::to_string(f) +
                                  " is degenerate (collinear corners); repair the mesh first");
    }
  }
  // Components: union of the vertices of each triangle.
  std::vector<int> parent(static_cast<size_t>(mesh_->num_vertices()));
  for (size_t v = 0; v < parent.size(); ++v) parent[v] = static_cast<int>(v);
  std::map<std::pair<int, int>, int> edge_faces;
  for (const Face& f : mesh_->faces()) {
    for (size_t k = 0; k < 3; ++k) {
      int a = f[k], b = f[(k + 1) % 3];
      parent[static_cast<size_t>(FindRoot(parent, a))] = FindRoot(parent, b);
      if (a > b) std::swap(a, b);
      ++edge_faces[{a, b}];
    }
  }
  std::vector<int> root_component(parent.size(), -1);
  component_.reserve(mesh_->faces().size());
  for (const Face& f : mesh_->faces()) {
    int& c = root_component[static_cast<size_t>(FindRoot(parent, f[0]))];
    if (c < 0) c = components_++;
    component_.push_back(c);
  }
  // A component is closed when each of its edges has exactly two triangles.
  component_closed_.assign(static_cast<size_t>(components_), true);
  for (const auto& [edge, faces] : edge_faces) {
    if (faces != 2) {
      const int c = root_component[static_cast<size_t>(FindRoot(parent, edge.first))];
      component_closed_[static_cast<size_t>(c)] = false;
    }
  }
  for (bool closed : component_closed_) closed_components_ += closed ? 1 : 0;
  std::vector<bool> in_closed(component_.size());
  for (size_t t = 0; t < component_.size(); ++t) {
    in_closed[t] = component_closed_[static_cast<size_t>(component_[t])];
  }
  impl_ = std::make_unique<Impl>(*mesh_, in_closed);
}

MeshIndex::~MeshIndex() = default;

namespace {

// Queries that decide collisions must not quietly answer "clear" for a NaN position.
void RequireFinite(const Vec3& p, const char* what) {
  if (!IsFinite(p))
    throw std::invalid_argument(std::string(what) + ": point " + ToString(p) + " is not finite");
}

void RequireRadius(double r) {
  if (!std::isfinite(r) || r < 0.0)
    throw std::invalid_argument("sphere radius " + std::to_string(r) + " must be finite and >= 0");
}

}  // namespace

std::optional<RayHit> MeshIndex::FirstHit(const Vec3& origin, const Vec3& direction,
                                          double max_distance) const {
  const double norm = direction.norm();
  if (!(norm > 0.0) || !IsFinite(origin) || !std::isfinite(norm)) return std::nullopt;
  const Vec3 unit = direction / norm;
  // The ray's second point as far out as the origin is from zero: origin + unit rounds back to
  // the origin once its coordinates pass 2^53, and CGAL's intersection with a degenerate ray
  // fails an assertion (found by fuzz_mesh on a mesh with coordinates of 1e31).
  const Vec3 second = origin + std::max(1.0, origin.cwiseAbs().maxCoeff()) * unit;
  if (!IsFinite(second) || second == origin) return std::nullopt;
  const Kernel::Ray_3 ray(ToPoint(origin), ToPoint(second));
  const auto hit = impl_->tree_.first_intersection(ray);
  if (!hit) return std::nullopt;
  Vec3 point;
  if (const Point* p = boost::get<Point>(&hit->first)) {
    point = ToVec(*p);
  } else if (const Kernel::Segment_3* s = boost::get<Kernel::Segment_3>(&hit->first)) {
    const Vec3 a = ToVec(s->source()), b = ToVec(s->target());
    point = (a - origin).norm() < (b - origin).norm() ? a : b;
  } else {
    return std::nullopt;
  }
  const double distance = (point - origin).dot(unit);
  if (distance > max_distance) return std::nullopt;
  return RayHit{impl_->Id(hit->second), distance, point};
}

bool MeshIndex::SegmentClear(const Vec3& a, const Vec3& b) const {
  RequireFinite(a, "SegmentClear");
  RequireFinite(b, "SegmentClear");
  if (a == b) return UnsignedDistance(a) > 0.0;
  return !impl_->tree_.do_intersect(Kernel::Segment_3(ToPoint(a), ToPoint(b)));
}

ClosestPoint MeshIndex::Closest(const Vec3& p) const {
  RequireFinite(p, "mesh distance");
  return impl_->Nearest(*mesh_, impl_->tree_, p);
}

double MeshIndex::SignedDistance(const Vec3& p) const {
  ClosestPoint c;
  return SignedDistance(p, &c);
}

double MeshIndex::SignedDistance(const Vec3& p, ClosestPoint* closest) const {
  const ClosestPoint& c = *closest = Closest(p);
  if (c.distance == 0.0) return 0.0;
  const Vec3 n =
      impl_->PseudoNormal(*mesh_, c.triangle, Impl::Locate(mesh_->triangle(c.triangle), c.point));
  return (p - c.point).dot(n) < 0.0 ? -c.distance : c.distance;
}

double MeshIndex::ObstacleDistance(const Vec3& p, ClosestPoint* closest) const {
  ClosestPoint nearest;
  const double signed_nearest = SignedDistance(p, &nearest);
  if (closest != nullptr) *closest = nearest;
  if (ComponentClosed(Component(nearest.triangle))) {
    // The nearest triangle is a closed component's: no open one is nearer, so the smaller
    // of the two terms is the signed distance to it.
    return signed_nearest;
  }
  if (!impl_->closed_tree_) return nearest.distance;  // no closed component at all
  // An open component is nearest; p may still lie inside a closed one (an open sheet inside
  // or through a closed body).
  const ClosestPoint solid = impl_->Nearest(*mesh_, *impl_->closed_tree_, p);
  if (solid.distance == 0.0) return nearest.distance;
  const Vec3 n = impl_->PseudoNormal(
      *mesh_, solid.triangle, Impl::Locate(mesh_->triangle(solid.triangle), solid.point));
  if ((p - solid.point).dot(n) >= 0.0) return nearest.distance;  // outside: +d ≥ the open term
  if (closest != nullptr) *closest = solid;
  return -solid.distance;
}

double MeshIndex::SphereClearance(const Vec3& c, double r) const {
  RequireRadius(r);
  return ObstacleDistance(c) - r;
}

namespace {

fcl::Transform3d CapsulePose(const Vec3& a, const Vec3& b) {
  fcl::Transform3d pose = fcl::Transform3d::Identity();
  const Vec3 axis = b - a;
  pose.linear() = Eigen::Quaterniond::FromTwoVectors(Vec3::UnitZ(), axis).toRotationMatrix();
  pose.translation() = 0.5 * (a + b);
  return pose;
}

}  // namespace

bool MeshIndex::SweptSphereClear(const Vec3& a, const Vec3& b, double r) const {
  return !SphereCollides(a, r) && !SphereCollides(b, r) && SweepClear(a, b, r);
}

bool MeshIndex::SweepClear(const Vec3& a, const Vec3& b, double r) const {
  RequireFinite(a, "SweepClear");
  RequireFinite(b, "SweepClear");
  RequireRadius(r);
  const double length = (b - a).norm();
  if (length <= 0.0) return true;
  auto capsule = std::make_shared<fcl::Capsuled>(r, length);
  const fcl::CollisionObjectd object(capsule, CapsulePose(a, b));
  fcl::CollisionRequestd request;
  fcl::CollisionResultd result;
  fcl::collide(&object, impl_->mesh_object_.get(), request, result);
  return !result.isCollision();
}

double MeshIndex::SweptSphereClearance(const Vec3& a, const Vec3& b, double r) const {
  const double ends = std::min(SphereClearance(a, r), SphereClearance(b, r));
  if (ends <= 0.0) return 0.0;
  const double length = (b - a).norm();
  if (length <= 0.0) return ends;
  auto capsule = std::make_shared<fcl::Capsuled>(r, length);
  const fcl::CollisionObjectd object(capsule, CapsulePose(a, b));
  fcl::DistanceRequestd request;
  request.enable_nearest_points = false;
  fcl::DistanceResultd result;
  fcl::distance(&object, impl_->mesh_object_.get(), request, result);
  return std::max(0.0, std::min(ends, result.min_distance));
}

}  // namespace insp::geometry
