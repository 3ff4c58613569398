#include "insp/perception/voxel_grid.h"

#include <gtest/gtest.h>

#include <map>
#include <random>
#include <tuple>

namespace insp::perception {
namespace {

using geometry::Vec3;

TEST(VoxelGrid, KeyCentreIsTheCellHoldingThePoint) {
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(-50.0, 50.0);
  for (int i = 0; i < 10000; ++i) {
    const Vec3 p(u(rng), u(rng), u(rng));
    const Vec3 c = VoxelCentre(VoxelKey(p, 0.1), 0.1);
    // analytic: the cell [floor(p/s) s, floor(p/s) s + s) has its centre within s/2 per axis.
    EXPECT_LE((p - c).cwiseAbs().maxCoeff(), 0.05 + 1e-12);
  }
  EXPECT_NEAR(
      (VoxelCentre(VoxelKey(Vec3(-0.01, 0.0, 0.19), 0.1), 0.1) - Vec3(-0.05, 0.05, 0.15)).norm(),
      0.0, 1e-15);
}

TEST(VoxelGrid, NeighbourKeyIsTheKeyOfTheOffsetCell) {
  const double s = 0.25;
  const Vec3 p(-3.1, 7.3, 0.01);
  int compared = 0;
  for (int di = -1; di <= 1; ++di)
    for (int dj = -1; dj <= 1; ++dj)
      for (int dk = -1; dk <= 1; ++dk) {
        EXPECT_EQ(NeighbourKey(VoxelKey(p, s), di, dj, dk), VoxelKey(p + s * Vec3(di, dj, dk), s));
        ++compared;
      }
  EXPECT_EQ(compared, 27);
}

TEST(VoxelGrid, DownsampleMatchesBruteForceCounts) {
  std::mt19937_64 rng(2);
  std::normal_distribution<double> g(0.0, 0.7);
  std::vector<Vec3> points;
  for (int i = 0; i < 5000; ++i) points.emplace_back(g(rng), g(rng) + 3.0, g(rng));
  // brute force: an ordered map of the floored coordinates.
  std::map<std::tuple<long, long, long>, int> want;
  for (const Vec3& p : points)
    ++want[{std::lround(std::floor(p.x() / 0.2)), std::lround(std::floor(p.y() / 0.2)),
            std::lround(std::floor(p.z() / 0.2))}];
  const std::vector<Voxel> got = VoxelDownsample(points, 0.2);
  ASSERT_EQ(got.size(), want.size());
  int total = 0;
  for (const Voxel& v : got) {
    const auto it = want.find({std::lround(std::floor(v.centre.x() / 0.2)),
                               std::lround(std::floor(v.centre.y() / 0.2)),
                               std::lround(std::floor(v.centre.z() / 0.2))});
    ASSERT_NE(it, want.end());
    EXPECT_EQ(v.points, it->second);
    total += v.points;
  }
  EXPECT_EQ(total, 5000);
  for (size_t i = 1; i < got.size(); ++i) EXPECT_LT(got[i - 1].key, got[i].key);
}

TEST(VoxelGrid, PointsOffTheGridThrow) {
  EXPECT_THROW(VoxelKey(Vec3(1e9, 0, 0), 0.1), std::invalid_argument);
  EXPECT_THROW(VoxelKey(Vec3(std::nan(""), 0, 0), 0.1), std::invalid_argument);
  EXPECT_THROW(VoxelDownsample({Vec3::Zero()}, 0.0), std::invalid_argument);
}

}  // namespace
}  // namespace insp::perception
