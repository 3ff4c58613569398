#include "insp/perception/structure_filter.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <unordered_map>
#include <utility>

#include "insp/perception/voxel_grid.h"

namespace insp::perception {

using geometry::Vec3;

namespace {

// Squared distance from p to the triangle abc: the closest point by Voronoi regions
// (C. Ericson, Real-Time Collision Detection, §5.1.5).
double PointTriangleDistance2(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0.0 && d2 <= 0.0) return ap.squaredNorm();
  const Vec3 bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0.0 && d4 <= d3) return bp.squaredNorm();
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) {
    const double v = d1 / (d1 - d3);
    return (ap - v * ab).squaredNorm();
  }
  const Vec3 cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0.0 && d5 <= d6) return cp.squaredNorm();
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) {
    const double w = d2 / (d2 - d6);
    return (ap - w * ac).squaredNorm();
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return (bp - w * (c - b)).squaredNorm();
  }
  const double denom = 1.0 / (va + vb + vc);
  const double v = vb * denom, w = vc * denom;
  return (ap - v * ab - w * ac).squaredNorm();
}

struct Tri {
  Vec3 a, b, c;
};

}  // namespace

class StructureFilter::Impl {
 public:
  Impl(const geometry::TriangleMesh& mesh, const StructureFilterOptions& o)
      : cell_(o.cell_size_m), tol2_(o.tolerance_m * o.tolerance_m) {
    tris_.reserve(static_cast<size_t>(mesh.num_triangles()));
    for (const geometry::Triangle& t : mesh.triangles()) tris_.push_back({t.a, t.b, t.c});
    // Completeness: if p lies in cell C (centre m) and dist(p, T) ≤ tol, then
    // dist(m, T) ≤ |m − p| + tol ≤ h + tol (h the half-diagonal), and C overlaps the box of T
    // grown by tol — so T is listed in C.
    const double h = 0.5 * std::sqrt(3.0) * cell_;
    const double reach2 = (o.tolerance_m + h) * (o.tolerance_m + h);
    std::vector<std::pair<uint64_t, uint32_t>> refs;
    for (size_t t = 0; t < tris_.size(); ++t) {
      const Tri& tri = tris_[t];
      const Vec3 lo = (tri.a.cwiseMin(tri.b).cwiseMin(tri.c).array() - o.tolerance_m).matrix();
      const Vec3 hi = (tri.a.cwiseMax(tri.b).cwiseMax(tri.c).array() + o.tolerance_m).matrix();
      const uint64_t base = VoxelKey(lo, cell_);
      const Vec3 base_centre = VoxelCentre(base, cell_);
      const int ni = static_cast<int>(std::floor(hi.x() / cell_) - std::floor(lo.x() / cell_));
      const int nj = static_cast<int>(std::floor(hi.y() / cell_) - std::floor(lo.y() / cell_));
      const int nk = static_cast<int>(std::floor(hi.z() / cell_) - std::floor(lo.z() / cell_));
      VoxelKey(hi, cell_);  // range check of the far corner
      for (int i = 0; i <= ni; ++i) {
        for (int j = 0; j <= nj; ++j) {
          for (int k = 0; k <= nk; ++k) {
            const Vec3 m = base_centre + cell_ * Vec3(i, j, k);
            if (PointTriangleDistance2(m, tri.a, tri.b, tri.c) > reach2) continue;
            refs.emplace_back(NeighbourKey(base, i, j, k), static_cast<uint32_t>(t));
          }
        }
      }
    }
    std::sort(refs.begin(), refs.end());
    ids_.reserve(refs.size());
    cells_.reserve(refs.size() / 4 + 1);
    for (size_t i = 0; i < refs.size();) {
      size_t j = i;
      while (j < refs.size() && refs[j].first == refs[i].first) ids_.push_back(refs[j++].second);
      cells_.emplace(refs[i].first, std::pair<uint32_t, uint32_t>(static_cast<uint32_t>(i),
                                                                  static_cast<uint32_t>(j - i)));
      i = j;
    }
  }

  // The triangles listed in p's cell, or none.
  std::pair<const uint32_t*, const uint32_t*> Candidates(const Vec3& p) const {
    const auto it = cells_.find(VoxelKey(p, cell_));
    if (it == cells_.end()) return {nullptr, nullptr};
    const uint32_t* begin = ids_.data() + it->second.first;
    return {begin, begin + it->second.second};
  }

  bool Near(const Vec3& p) const {
    const auto [begin, end] = Candidates(p);
    for (const uint32_t* t = begin; t != end; ++t) {
      const Tri& tri = tris_[*t];
      if (PointTriangleDistance2(p, tri.a, tri.b, tri.c) <= tol2_) return true;
    }
    return false;
  }

  double Distance(const Vec3& p) const {
    const auto [begin, end] = Candidates(p);
    double best = geometry::kInfinity;
    for (const uint32_t* t = begin; t != end; ++t) {
      const Tri& tri = tris_[*t];
      best = std::min(best, PointTriangleDistance2(p, tri.a, tri.b, tri.c));
    }
    return std::sqrt(best);
  }

  size_t cells() const { return cells_.size(); }
  size_t references() const { return ids_.size(); }

 private:
  double cell_;
  double tol2_;
  std::vector<Tri> tris_;
  std::unordered_map<uint64_t, std::pair<uint32_t, uint32_t>> cells_;  // key → [first, count)
  std::vector<uint32_t> ids_;
};

bool StructureFilterOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& text) {
    if (why) *why = text;
    return false;
  };
  if (!(tolerance_m >= 0.0) || !std::isfinite(tolerance_m))
    return fail("structure tolerance_m must be finite and >= 0");
  if (!(ground_tolerance_m >= 0.0) || !std::isfinite(ground_tolerance_m))
    return fail("structure ground_tolerance_m must be finite and >= 0");
  if (!(cell_size_m > 0.0) || !std::isfinite(cell_size_m))
    return fail("structure cell_size_m must be finite and > 0");
  return true;
}

StructureFilter::StructureFilter(const geometry::TriangleMesh& mesh, double ground_z,
                                 const StructureFilterOptions& options)
    : options_(options), ground_z_(ground_z) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("structure filter options: " + why);
  if (!std::isfinite(ground_z))
    throw std::invalid_argument("structure filter: ground_z is not finite");
  impl_ = std::make_unique<Impl>(mesh, options);
}

StructureFilter::~StructureFilter() = default;
StructureFilter::StructureFilter(StructureFilter&&) noexcept = default;
StructureFilter& StructureFilter::operator=(StructureFilter&&) noexcept = default;

StructureFilter::Label StructureFilter::Classify(const Vec3& p) const {
  if (!geometry::IsFinite(p))
    throw std::invalid_argument("structure filter: point " + geometry::ToString(p) +
                                " is not finite");
  if (p.z() - ground_z_ <= options_.ground_tolerance_m) return Label::kGround;
  return impl_->Near(p) ? Label::kStructure : Label::kUnknown;
}

double StructureFilter::NearStructureDistance(const Vec3& p) const { return impl_->Distance(p); }
size_t StructureFilter::cells() const { return impl_->cells(); }
size_t StructureFilter::references() const { return impl_->references(); }

}  // namespace insp::perception
