// A voxel grid over the world: integer cell coordinates packed into one 64-bit key, and
// downsampling of a point set to the occupied voxels.
#pragma once

#include <cstdint>
#include <vector>

#include "insp/geometry/types.h"

namespace insp::perception {

/// Cell (i, j, k) = floor(p / size) per axis, packed as 21 bits each (±1,048,575 cells: ±104 km
/// at 0.1 m). Throws std::invalid_argument for a non-finite point or one off the grid.
uint64_t VoxelKey(const geometry::Vec3& p, double voxel_size);
/// The centre of the voxel with that key.
geometry::Vec3 VoxelCentre(uint64_t key, double voxel_size);
/// The key of the voxel offset by (di, dj, dk) cells (no range check: stay within ±1 of a key
/// made by VoxelKey away from the grid's edge).
uint64_t NeighbourKey(uint64_t key, int di, int dj, int dk);

struct Voxel {
  uint64_t key = 0;
  geometry::Vec3 centre = geometry::Vec3::Zero();  // of the cell, not of its points
  int points = 0;                                  // how many input points fell in it
};

/// The occupied voxels of `points`, sorted by key (deterministic).
std::vector<Voxel> VoxelDownsample(const std::vector<geometry::Vec3>& points, double voxel_size);

}  // namespace insp::perception
