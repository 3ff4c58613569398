#include "insp/perception/voxel_grid.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace insp::perception {
namespace {

constexpr int64_t kOffset = int64_t{1} << 20;  // cell −2^20 → field 0
constexpr uint64_t kMask = (uint64_t{1} << 21) - 1;

uint64_t Pack(int64_t i, int64_t j, int64_t k) {
  return (static_cast<uint64_t>(i + kOffset) << 42) | (static_cast<uint64_t>(j + kOffset) << 21) |
         static_cast<uint64_t>(k + kOffset);
}

void Unpack(uint64_t key, int64_t* i, int64_t* j, int64_t* k) {
  *i = static_cast<int64_t>((key >> 42) & kMask) - kOffset;
  *j = static_cast<int64_t>((key >> 21) & kMask) - kOffset;
  *k = static_cast<int64_t>(key & kMask) - kOffset;
}

}  // namespace

uint64_t VoxelKey(const geometry::Vec3& p, double voxel_size) {
  int64_t c[3];
  for (int a = 0; a < 3; ++a) {
    const double f = std::floor(p[a] / voxel_size);
    if (!(f >= -static_cast<double>(kOffset) && f < static_cast<double>(kOffset))) {
      throw std::invalid_argument("voxel grid: point " + geometry::ToString(p) +
                                  " is not finite or off the grid of " +
                                  std::to_string(voxel_size) + " m cells");
    }
    c[a] = static_cast<int64_t>(f);
  }
  return Pack(c[0], c[1], c[2]);
}

geometry::Vec3 VoxelCentre(uint64_t key, double voxel_size) {
  int64_t i, j, k;
  Unpack(key, &i, &j, &k);
  return geometry::Vec3((static_cast<double>(i) + 0.5) * voxel_size,
                        (static_cast<double>(j) + 0.5) * voxel_size,
                        (static_cast<double>(k) + 0.5) * voxel_size);
}

uint64_t NeighbourKey(uint64_t key, int di, int dj, int dk) {
  int64_t i, j, k;
  Unpack(key, &i, &j, &k);
  return Pack(i + di, j + dj, k + dk);
}

std::vector<Voxel> VoxelDownsample(const std::vector<geometry::Vec3>& points, double voxel_size) {
  if (!(voxel_size > 0.0) || !std::isfinite(voxel_size))
    throw std::invalid_argument("voxel size " + std::to_string(voxel_size) + " must be > 0");
  std::vector<uint64_t> keys;
  keys.reserve(points.size());
  for (const geometry::Vec3& p : points) keys.push_back(VoxelKey(p, voxel_size));
  std::sort(keys.begin(), keys.end());
  std::vector<Voxel> voxels;
  for (size_t i = 0; i < keys.size();) {
    size_t j = i;
    while (j < keys.size() && keys[j] == keys[i]) ++j;
    voxels.push_back(Voxel{keys[i], VoxelCentre(keys[i], voxel_size), static_cast<int>(j - i)});
    i = j;
  }
  return voxels;
}

}  // namespace insp::perception
