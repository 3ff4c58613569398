#include "insp/perception/obstacle_map.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <stdexcept>
#include <unordered_map>

#include "insp/perception/clustering.h"
#include "insp/perception/obstacle_fit.h"
#include "insp/perception/voxel_grid.h"

namespace insp::perception {

using geometry::Vec3;

bool ObstacleMapOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& text) {
    if (why) *why = text;
    return false;
  };
  if (!structure.IsValid(why)) return false;
  if (!(voxel_size_m > 0.0) || !std::isfinite(voxel_size_m))
    return fail("voxel_size_m must be finite and > 0");
  if (!(cluster_tolerance_m > 0.0) || !std::isfinite(cluster_tolerance_m))
    return fail("cluster_tolerance_m must be finite and > 0");
  if (min_neighbour_returns < 1) return fail("min_neighbour_returns must be >= 1");
  if (min_cluster_points < 1) return fail("min_cluster_points must be >= 1");
  if (confirm_scans < 1) return fail("confirm_scans must be >= 1");
  if (forget_after_scans < 1) return fail("forget_after_scans must be >= 1");
  if (!(range_noise_sigma_m >= 0.0) || !std::isfinite(range_noise_sigma_m))
    return fail("range_noise_sigma_m must be finite and >= 0");
  if (!(noise_sigmas >= 0.0) || !std::isfinite(noise_sigmas))
    return fail("noise_sigmas must be finite and >= 0");
  if (!(min_radius_m > 0.0) || !std::isfinite(min_radius_m))
    return fail("min_radius_m must be finite and > 0");
  return mvee.IsValid(why);
}

double ObstacleMapOptions::inflation_m() const {
  return 0.5 * std::sqrt(3.0) * voxel_size_m + noise_sigmas * range_noise_sigma_m;
}

namespace {

struct Track {
  SensedObstacle state;
  std::vector<uint64_t> voxels;  // keys, in the order they were added
  bool has_fit = false;
  bool dirty = false;
};

}  // namespace

class ObstacleMap::Impl {
 public:
  Impl(const geometry::TriangleMesh& structure, double ground_z, const ObstacleMapOptions& o)
      : options_(o), filter_(structure, ground_z, o.structure) {
    fit_.min_radius_m = o.min_radius_m;
    fit_.inflation_m = o.inflation_m();
    fit_.mvee = o.mvee;
  }

  ScanUpdate Update(const geometry::RangeScan& scan) {
    ++updates_;
    ScanUpdate out;
    out.points = static_cast<int>(scan.points.size());
    // 1. Drop what is known: ground, structure.
    std::vector<Vec3> rest;
    for (size_t i = 0; i < scan.points.size(); ++i) {
      const Vec3& p = scan.points[i];
      if (!geometry::IsFinite(p))
        throw std::invalid_argument("scan " + std::to_string(scan.index) + ": point " +
                                    std::to_string(i) + " " + geometry::ToString(p) +
                                    " is not finite");
      switch (filter_.Classify(p)) {
        case StructureFilter::Label::kGround:
          ++out.ground;
          break;
        case StructureFilter::Label::kStructure:
          ++out.structure;
          break;
        case StructureFilter::Label::kUnknown:
          rest.push_back(p);
          break;
      }
    }
    // 2. Voxels and their clusters.
    const std::vector<Voxel> voxels = SupportedVoxels(rest, &out);
    std::vector<Vec3> centres;
    centres.reserve(voxels.size());
    for (const Voxel& v : voxels) centres.push_back(v.centre);
    const auto clusters = EuclideanClusters(centres, options_.cluster_tolerance_m, 1);
    out.clusters = static_cast<int>(clusters.size());
    const std::vector<int> before = ConfirmedRevisions();

    // 3. Associate every cluster with the tracks it comes within the tolerance of.
    for (const std::vector<int>& cluster : clusters) {
      int returns = 0;
      std::vector<int> touched;
      for (int i : cluster) {
        returns += voxels[static_cast<size_t>(i)].points;
        Touching(voxels[static_cast<size_t>(i)], &touched);
      }
      std::sort(touched.begin(), touched.end());
      touched.erase(std::unique(touched.begin(), touched.end()), touched.end());
      const bool sighting = returns >= options_.min_cluster_points;
      if (touched.empty() && !sighting) {
        ++out.noise_clusters;
        continue;
      }
      int id;
      if (touched.empty()) {
        id = next_id_++;
        Track& t = tracks_[id];
        t.state.id = id;
        ++out.created;
      } else {
        id = touched.front();
        for (size_t k = 1; k < touched.size(); ++k) {
          Merge(id, touched[k]);
          ++out.merged;
        }
      }
      Track& t = tracks_.at(id);
      for (int i : cluster) Add(&t, voxels[static_cast<size_t>(i)]);
      if (sighting && t.state.last_seen != updates_) {
        ++t.state.scans_seen;
        t.state.last_seen = updates_;
      }
    }

    // 4. Confirm, forget, refit.
    for (auto it = tracks_.begin(); it != tracks_.end();) {
      Track& t = it->second;
      if (!t.state.confirmed && t.state.scans_seen >= options_.confirm_scans) {
        t.state.confirmed = true;
        ++out.confirmed;
      }
      if (!t.state.confirmed && updates_ - t.state.last_seen >= options_.forget_after_scans) {
        for (uint64_t key : t.voxels) Unindex(key);
        it = tracks_.erase(it);
        ++out.forgotten;
        continue;
      }
      if (t.dirty) {
        Refit(&t);
        ++out.refitted;
      }
      ++it;
    }
    out.obstacles_changed = ConfirmedRevisions() != before;
    return out;
  }

  std::vector<geometry::Ellipsoid> Obstacles() const {
    std::vector<geometry::Ellipsoid> out;
    for (const auto& [id, t] : tracks_)
      if (t.state.confirmed && t.has_fit) out.push_back(t.state.ellipsoid);
    return out;
  }

  std::vector<SensedObstacle> Tracks() const {
    std::vector<SensedObstacle> out;
    for (const auto& [id, t] : tracks_) out.push_back(t.state);
    return out;
  }

  const ObstacleMapOptions& options() const { return options_; }
  const StructureFilter& filter() const { return filter_; }
  int64_t updates() const { return updates_; }

 private:
  // The occupied voxels of the remaining returns, without the isolated ones.
  std::vector<Voxel> SupportedVoxels(const std::vector<Vec3>& rest, ScanUpdate* out) const {
    const std::vector<Voxel> all = VoxelDownsample(rest, options_.voxel_size_m);
    out->voxels = static_cast<int>(all.size());
    auto count = [&](uint64_t key) {  // `all` is sorted by key
      const auto it = std::lower_bound(all.begin(), all.end(), key,
                                       [](const Voxel& v, uint64_t k) { return v.key < k; });
      return it != all.end() && it->key == key ? it->points : 0;
    };
    std::vector<Voxel> kept;
    kept.reserve(all.size());
    for (const Voxel& v : all) {
      int support = 0;
      for (int di = -1; di <= 1 && support < options_.min_neighbour_returns; ++di)
        for (int dj = -1; dj <= 1; ++dj)
          for (int dk = -1; dk <= 1; ++dk) support += count(NeighbourKey(v.key, di, dj, dk));
      if (support >= options_.min_neighbour_returns) {
        kept.push_back(v);
      } else {
        ++out->isolated;
      }
    }
    return kept;
  }

  // (id, revision) of the confirmed tracks: equal before and after ⇔ nothing changed.
  std::vector<int> ConfirmedRevisions() const {
    std::vector<int> out;
    for (const auto& [id, t] : tracks_) {
      if (!t.state.confirmed) continue;
      out.push_back(id);
      out.push_back(t.state.revision);
    }
    return out;
  }

  uint64_t CoarseKey(const Vec3& p) const { return VoxelKey(p, options_.cluster_tolerance_m); }

  // Appends the tracks owning a voxel within cluster_tolerance_m of v.
  void Touching(const Voxel& v, std::vector<int>* touched) const {
    if (const auto own = owner_.find(v.key); own != owner_.end()) {
      touched->push_back(own->second);
      return;  // a voxel is closest to itself; its neighbours are that track's or merged in
    }
    const double tol2 = options_.cluster_tolerance_m * options_.cluster_tolerance_m;
    const uint64_t base = CoarseKey(v.centre);
    for (int di = -1; di <= 1; ++di) {
      for (int dj = -1; dj <= 1; ++dj) {
        for (int dk = -1; dk <= 1; ++dk) {
          const auto cell = coarse_.find(NeighbourKey(base, di, dj, dk));
          if (cell == coarse_.end()) continue;
          for (uint64_t key : cell->second) {
            const int track = owner_.at(key);
            if (std::find(touched->begin(), touched->end(), track) != touched->end()) continue;
            if ((VoxelCentre(key, options_.voxel_size_m) - v.centre).squaredNorm() <= tol2)
              touched->push_back(track);
          }
        }
      }
    }
  }

  void Add(Track* t, const Voxel& v) {
    if (owner_.count(v.key)) return;  // already this track's (merged before)
    owner_[v.key] = t->state.id;
    coarse_[CoarseKey(v.centre)].push_back(v.key);
    t->voxels.push_back(v.key);
    t->state.voxels = static_cast<int>(t->voxels.size());
    // A voxel inside the current core changes nothing: the core still encloses every centre.
    if (!t->has_fit || t->state.core.Level(v.centre) > 1.0) t->dirty = true;
  }

  void Merge(int into, int from) {
    Track& a = tracks_.at(into);
    Track& b = tracks_.at(from);
    for (uint64_t key : b.voxels) {
      owner_[key] = into;
      a.voxels.push_back(key);
    }
    a.state.voxels = static_cast<int>(a.voxels.size());
    a.state.scans_seen = std::max(a.state.scans_seen, b.state.scans_seen);
    a.state.last_seen = std::max(a.state.last_seen, b.state.last_seen);
    a.state.confirmed = a.state.confirmed || b.state.confirmed;
    a.dirty = true;
    tracks_.erase(from);
  }

  void Unindex(uint64_t key) {
    owner_.erase(key);
    const auto cell = coarse_.find(CoarseKey(VoxelCentre(key, options_.voxel_size_m)));
    std::erase(cell->second, key);
    if (cell->second.empty()) coarse_.erase(cell);
  }

  void Refit(Track* t) {
    std::vector<Vec3> centres;
    centres.reserve(t->voxels.size());
    for (uint64_t key : t->voxels) centres.push_back(VoxelCentre(key, options_.voxel_size_m));
    const ObstacleFit fit = FitObstacleEllipsoid(centres, fit_);
    const std::string name = "sensed-" + std::to_string(t->state.id);
    t->state.core = fit.core;
    t->state.core.name = name;
    t->state.ellipsoid = fit.inflated;
    t->state.ellipsoid.name = name;
    ++t->state.revision;
    t->has_fit = true;
    t->dirty = false;
  }

  ObstacleMapOptions options_;
  StructureFilter filter_;
  ObstacleFitOptions fit_;
  std::map<int, Track> tracks_;                                 // by id: deterministic order
  std::unordered_map<uint64_t, int> owner_;                     // voxel key → track id
  std::unordered_map<uint64_t, std::vector<uint64_t>> coarse_;  // cell of cluster_tolerance_m
  int next_id_ = 1;
  int64_t updates_ = 0;
};

ObstacleMap::ObstacleMap(const geometry::TriangleMesh& structure, double ground_z,
                         const ObstacleMapOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("obstacle map options: " + why);
  impl_ = std::make_unique<Impl>(structure, ground_z, options);
}

ObstacleMap::~ObstacleMap() = default;
ObstacleMap::ObstacleMap(ObstacleMap&&) noexcept = default;
ObstacleMap& ObstacleMap::operator=(ObstacleMap&&) noexcept = default;

const ObstacleMapOptions& ObstacleMap::options() const { return impl_->options(); }
const StructureFilter& ObstacleMap::structure_filter() const { return impl_->filter(); }
ScanUpdate ObstacleMap::Update(const geometry::RangeScan& scan) { return impl_->Update(scan); }
std::vector<geometry::Ellipsoid> ObstacleMap::Obstacles() const { return impl_->Obstacles(); }
std::vector<SensedObstacle> ObstacleMap::Tracks() const { return impl_->Tracks(); }
int64_t ObstacleMap::updates() const { return impl_->updates(); }

}  // namespace insp::perception
