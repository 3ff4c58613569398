#include "insp/perception/obstacle_map.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <optional>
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
  if (!(support_angle_rad >= 0.0) || !(support_angle_rad <= 0.1))
    return fail("support_angle_rad must be in [0, 0.1]");
  if (!(min_hit_ratio >= 0.0 && min_hit_ratio <= 1.0))
    return fail("min_hit_ratio must be in [0, 1]");
  if (!(min_new_track_range_m >= 0.0) || !std::isfinite(min_new_track_range_m))
    return fail("min_new_track_range_m must be finite and >= 0");
  if (min_cluster_points < 1) return fail("min_cluster_points must be >= 1");
  if (confirm_scans < 1) return fail("confirm_scans must be >= 1");
  if (confirm_voxels < 1) return fail("confirm_voxels must be >= 1");
  if (forget_after_scans < 1) return fail("forget_after_scans must be >= 1");
  if (!(free_space_bin_rad > 0.0) || !(free_space_bin_rad <= 0.2))
    return fail("free_space_bin_rad must be in (0, 0.2]");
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
  int revisited = 0;             // voxels hit in at least two scans
  bool has_fit = false;
  bool dirty = false;
};

struct VoxelState {
  int track = 0;
  int scans_hit = 0;     // scans with a return in this voxel
  int64_t last_hit = 0;  // the update of the latest
};

// Square bins of directions from a scan's origin (world frame): `bin` rad of azimuth (columns,
// wrapping around) by `bin` rad of elevation (rows, from −π/2 to π/2).
struct DirectionBins {
  DirectionBins(const Vec3& origin_in, double bin_in)
      : origin(origin_in),
        bin(bin_in),
        columns(static_cast<int>(std::ceil(2.0 * M_PI / bin_in))),
        rows(static_cast<int>(std::ceil(M_PI / bin_in)) + 1) {}

  size_t cells() const { return static_cast<size_t>(columns) * static_cast<size_t>(rows); }
  int Column(double azimuth) const {  // azimuth in [−π, π]
    return std::clamp(static_cast<int>((azimuth + M_PI) / bin), 0, columns - 1);
  }
  int Row(double elevation) const {  // clamped to [−π/2, π/2]
    return std::clamp(static_cast<int>((elevation + M_PI / 2) / bin), 0, rows - 1);
  }
  int Column(const Vec3& unit) const { return Column(std::atan2(unit.y(), unit.x())); }
  int Row(const Vec3& unit) const { return Row(std::asin(std::clamp(unit.z(), -1.0, 1.0))); }
  size_t Cell(int row, int column) const {
    return static_cast<size_t>(row) * static_cast<size_t>(columns) + static_cast<size_t>(column);
  }
  size_t Index(const Vec3& unit) const { return Cell(Row(unit), Column(unit)); }

  Vec3 origin;
  double bin;
  int columns, rows;
};

// The returns of one scan by direction bin (azimuth × elevation, world frame), to count the
// beams that enter a voxel and how many of them stop in it.
class ReturnBins {
 public:
  ReturnBins(const geometry::RangeScan& scan, double bin)
      : bins_(scan.origin, bin),
        start_(bins_.cells() + 1, 0),
        nearest_(bins_.cells(), geometry::kInfinity) {
    // Counting sort of the returns by bin: start_[b] … start_[b + 1] are bin b's.
    std::vector<size_t> bin_of(scan.points.size());
    for (size_t i = 0; i < scan.points.size(); ++i) {
      const Vec3 d = scan.points[i] - bins_.origin;
      const double r = d.norm();
      bin_of[i] = r > 0.0 ? bins_.Index(d / r) : kNone;
      if (bin_of[i] == kNone) continue;
      ++start_[bin_of[i] + 1];
      nearest_[bin_of[i]] = std::min(nearest_[bin_of[i]], r);
    }
    for (size_t b = 1; b < start_.size(); ++b) start_[b] += start_[b - 1];
    points_.resize(start_.back());
    std::vector<size_t> fill(start_.begin(), start_.end() - 1);
    for (size_t i = 0; i < scan.points.size(); ++i)
      if (bin_of[i] != kNone) points_[fill[bin_of[i]]++] = scan.points[i];
  }

  // The nearest return in the direction of p and the 8 bins around it (so that a voxel on an
  // obstacle's silhouette, seen from the side, is not taken for seen through), +∞ when they
  // hold none: a voxel whose bins hold returns only beyond it was seen through.
  double Nearest(const Vec3& p, double* range) const {
    const Vec3 d = p - bins_.origin;
    *range = d.norm();
    if (!(*range > 0.0)) return 0.0;
    const Vec3 unit = d / *range;
    const int c = bins_.Column(unit), r = bins_.Row(unit);
    double nearest = geometry::kInfinity;
    for (int dr = -1; dr <= 1; ++dr) {
      const int rr = std::clamp(r + dr, 0, bins_.rows - 1);
      for (int dc = -1; dc <= 1; ++dc) {
        const int cc = (c + dc + bins_.columns) % bins_.columns;  // the azimuth wraps around
        nearest = std::min(nearest, nearest_[bins_.Cell(rr, cc)]);
      }
    }
    return nearest;
  }

  // Of the returns whose beam enters the axis-aligned box [lo, hi]: how many stop in it or
  // within `margin` beyond its far side (hits: the noise of a return on a surface in the box
  // may carry it that far), and how many lie further (the beam went through). A box around the
  // origin counts as all hits.
  void Count(const Vec3& lo, const Vec3& hi, double margin, int* hits, int* through) const {
    *hits = *through = 0;
    const Vec3& origin = bins_.origin;
    const Vec3 d = 0.5 * (lo + hi) - origin;
    const double r = d.norm(), radius = 0.5 * (hi - lo).norm();
    if (!(r > radius)) return;
    // The bins of the box's bounding cone: elevation ± α, azimuth ± α / cos(elevation).
    const double alpha = std::asin(radius / r);
    const double elevation = std::asin(std::clamp(d.z() / r, -1.0, 1.0));
    const int row_lo = bins_.Row(elevation - alpha), row_hi = bins_.Row(elevation + alpha);
    const double widest = std::max(std::abs(elevation - alpha), std::abs(elevation + alpha));
    const double half_azimuth = widest + bins_.bin >= M_PI / 2 ? M_PI : alpha / std::cos(widest);
    const int span = static_cast<int>(std::ceil(half_azimuth / bins_.bin)) + 1;
    const int column = bins_.Column(std::atan2(d.y(), d.x()));
    const bool all_columns = 2 * span + 1 >= bins_.columns;
    for (int row = row_lo; row <= row_hi; ++row) {
      for (int k = all_columns ? 0 : -span; k <= (all_columns ? bins_.columns - 1 : span); ++k) {
        const int c = all_columns ? k : (column + k + bins_.columns) % bins_.columns;
        const size_t b = bins_.Cell(row, c);
        for (size_t i = start_[b]; i < start_[b + 1]; ++i) {
          const Vec3 ray = points_[i] - origin;
          const double range = ray.norm();
          double enter = 0.0, leave = geometry::kInfinity;  // slab test, in units of range
          for (int axis = 0; axis < 3 && enter <= leave; ++axis) {
            const double o = origin[axis], v = ray[axis] / range;
            if (v == 0.0) {
              if (o < lo[axis] || o > hi[axis]) leave = -1.0;
              continue;
            }
            double t0 = (lo[axis] - o) / v, t1 = (hi[axis] - o) / v;
            if (t0 > t1) std::swap(t0, t1);
            enter = std::max(enter, t0);
            leave = std::min(leave, t1);
          }
          if (enter > leave) continue;  // the beam misses the box
          if (range > leave + margin) {
            ++*through;
          } else if (range >= enter) {
            ++*hits;
          }
        }
      }
    }
  }

 private:
  static constexpr size_t kNone = static_cast<size_t>(-1);
  DirectionBins bins_;
  std::vector<size_t> start_;
  std::vector<Vec3> points_;
  std::vector<double> nearest_;  // per bin, the nearest return's range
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
    // The scan's returns by direction, made once when the seen-through test or carving needs
    // them.
    std::optional<ReturnBins> bins;
    // 2. Voxels (supported, not seen through) and their clusters.
    const std::vector<Voxel> voxels =
        StoppingVoxels(scan, SupportedVoxels(rest, scan.origin, &out), &bins, &out);
    std::vector<Vec3> centres;
    centres.reserve(voxels.size());
    for (const Voxel& v : voxels) centres.push_back(v.centre);
    const auto clusters = EuclideanClusters(centres, options_.cluster_tolerance_m, 1);
    out.clusters = static_cast<int>(clusters.size());
    const std::vector<int> before = ConfirmedRevisions();

    // 3. Associate every cluster with the tracks it comes within the tolerance of.
    for (const std::vector<int>& cluster : clusters) {
      int returns = 0;
      double farthest = 0.0;
      std::vector<int> touched;
      for (int i : cluster) {
        const Voxel& v = voxels[static_cast<size_t>(i)];
        returns += v.points;
        farthest = std::max(farthest, (v.centre - scan.origin).norm());
        Touching(v, &touched);
      }
      std::sort(touched.begin(), touched.end());
      touched.erase(std::unique(touched.begin(), touched.end()), touched.end());
      const bool sighting = returns >= options_.min_cluster_points;
      if (touched.empty() && (!sighting || farthest < options_.min_new_track_range_m)) {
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

    // 4. Free space: voxels of unconfirmed obstacles that this scan's beams went through.
    if (options_.carve_free_space) out.carved = Carve(scan, &bins);

    // 5. Confirm, forget, refit.
    for (auto it = tracks_.begin(); it != tracks_.end();) {
      Track& t = it->second;
      if (!t.state.confirmed && t.state.scans_seen >= options_.confirm_scans &&
          t.revisited >= options_.confirm_voxels) {
        t.state.confirmed = true;
        ++out.confirmed;
      }
      if (!t.state.confirmed &&
          (t.voxels.empty() || updates_ - t.state.last_seen >= options_.forget_after_scans)) {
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
  // The occupied voxels of the remaining returns, without the isolated ones. The neighbourhood
  // grows with the range, as the spacing of the beams does: at range r the returns are counted
  // in the 27 cells of the first grid (voxel × 2^l) whose cell is at least r · support_angle.
  std::vector<Voxel> SupportedVoxels(const std::vector<Vec3>& rest, const Vec3& origin,
                                     ScanUpdate* out) const {
    const std::vector<Voxel> all = VoxelDownsample(rest, options_.voxel_size_m);
    out->voxels = static_cast<int>(all.size());
    constexpr int kLevels = 5;  // cells of 1, 2, 4, 8, 16 voxels
    std::array<std::unordered_map<uint64_t, int>, kLevels> counts;
    std::array<bool, kLevels> built{};
    auto count = [&](int level, uint64_t key) {
      if (level == 0) {  // `all` is sorted by key
        const auto it = std::lower_bound(all.begin(), all.end(), key,
                                         [](const Voxel& v, uint64_t k) { return v.key < k; });
        return it != all.end() && it->key == key ? it->points : 0;
      }
      const auto it = counts[static_cast<size_t>(level)].find(key);
      return it == counts[static_cast<size_t>(level)].end() ? 0 : it->second;
    };
    std::vector<Voxel> kept;
    kept.reserve(all.size());
    for (const Voxel& v : all) {
      const double want = (v.centre - origin).norm() * options_.support_angle_rad;
      int level = 0;
      while (level + 1 < kLevels && options_.voxel_size_m * (1 << level) < want) ++level;
      const double cell = options_.voxel_size_m * (1 << level);
      if (level > 0 && !built[static_cast<size_t>(level)]) {
        for (const Voxel& w : all)
          counts[static_cast<size_t>(level)][VoxelKey(w.centre, cell)] += w.points;
        built[static_cast<size_t>(level)] = true;
      }
      const uint64_t key = level == 0 ? v.key : VoxelKey(v.centre, cell);
      int support = 0;
      for (int di = -1; di <= 1 && support < options_.min_neighbour_returns; ++di)
        for (int dj = -1; dj <= 1; ++dj)
          for (int dk = -1; dk <= 1; ++dk) support += count(level, NeighbourKey(key, di, dj, dk));
      if (support >= options_.min_neighbour_returns) {
        kept.push_back(v);
      } else {
        ++out->isolated;
      }
    }
    return kept;
  }

  // The voxels of `candidates` that stop at least min_hit_ratio of the scan's beams entering
  // them (all the scan's returns count, the structure's and the ground's too: a beam through a
  // voxel may end on either).
  std::vector<Voxel> StoppingVoxels(const geometry::RangeScan& scan, std::vector<Voxel> candidates,
                                    std::optional<ReturnBins>* binned, ScanUpdate* out) const {
    if (options_.min_hit_ratio <= 0.0 || candidates.empty()) return candidates;
    if (!*binned) binned->emplace(scan, options_.free_space_bin_rad);
    const ReturnBins& bins = **binned;
    const Vec3 half = Vec3::Constant(0.5 * options_.voxel_size_m);
    std::vector<Voxel> kept;
    kept.reserve(candidates.size());
    for (const Voxel& v : candidates) {
      int hits = 0, through = 0;
      bins.Count(v.centre - half, v.centre + half, options_.inflation_m(), &hits, &through);
      if (through > 0 && hits < options_.min_hit_ratio * (hits + through)) {
        ++out->seen_through;
      } else {
        kept.push_back(v);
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
      touched->push_back(own->second.track);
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
            const int track = owner_.at(key).track;
            if (std::find(touched->begin(), touched->end(), track) != touched->end()) continue;
            if ((VoxelCentre(key, options_.voxel_size_m) - v.centre).squaredNorm() <= tol2)
              touched->push_back(track);
          }
        }
      }
    }
  }

  void Add(Track* t, const Voxel& v) {
    if (const auto own = owner_.find(v.key); own != owner_.end()) {  // this track's already
      VoxelState& state = own->second;
      if (state.last_hit != updates_) {
        state.last_hit = updates_;
        if (++state.scans_hit == 2) ++t->revisited;
      }
      return;
    }
    owner_[v.key] = VoxelState{t->state.id, 1, updates_};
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
      owner_.at(key).track = into;
      a.voxels.push_back(key);
    }
    a.revisited += b.revisited;
    a.state.voxels = static_cast<int>(a.voxels.size());
    a.state.scans_seen = std::max(a.state.scans_seen, b.state.scans_seen);
    a.state.last_seen = std::max(a.state.last_seen, b.state.last_seen);
    a.state.confirmed = a.state.confirmed || b.state.confirmed;
    a.dirty = true;
    tracks_.erase(from);
  }

  // Removes from the unconfirmed tracks the voxels not hit by this scan whose direction holds
  // returns only farther than the voxel by more than the inflation margin: the beams passed
  // through them (a spurious return there never repeats). Confirmed obstacles are kept.
  int Carve(const geometry::RangeScan& scan, std::optional<ReturnBins>* image) {
    const double margin = options_.inflation_m();
    int carved = 0;
    for (auto& [id, t] : tracks_) {
      if (t.state.confirmed) continue;
      std::vector<uint64_t> kept;
      kept.reserve(t.voxels.size());
      for (uint64_t key : t.voxels) {
        const VoxelState& state = owner_.at(key);
        if (state.last_hit != updates_) {
          if (!*image) image->emplace(scan, options_.free_space_bin_rad);
          double range;
          const double nearest = (*image)->Nearest(VoxelCentre(key, options_.voxel_size_m), &range);
          if (std::isfinite(nearest) && nearest > range + margin) {
            if (state.scans_hit >= 2) --t.revisited;
            Unindex(key);
            ++carved;
            t.dirty = true;
            continue;
          }
        }
        kept.push_back(key);
      }
      t.voxels = std::move(kept);
      t.state.voxels = static_cast<int>(t.voxels.size());
    }
    return carved;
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
  std::unordered_map<uint64_t, VoxelState> owner_;              // voxel key → its track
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
