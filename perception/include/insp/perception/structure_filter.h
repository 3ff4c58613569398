// Drops the returns that belong to what is already known: the structure mesh (within a
// tolerance of its surface) and the ground plane. Exact — a point is dropped iff its distance
// to the nearest triangle is ≤ tolerance_m, or it is ≤ ground_tolerance_m above the ground
// (or below it) — and fast: a hashed grid around the mesh lists, per cell, every triangle that
// can be within the tolerance of a point in the cell; cells far from the mesh are not stored.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "insp/geometry/mesh.h"

namespace insp::perception {

struct StructureFilterOptions {
  /// Returns within this distance (m) of the mesh surface are the structure's. Keep it above a
  /// few range-noise σ plus how far the real structure may be from its mesh (0.15 m: 7σ at
  /// σ = 2 cm, 3σ at σ = 5 cm).
  double tolerance_m = 0.15;
  /// Returns at most this high (m) above the ground plane are the ground's.
  double ground_tolerance_m = 0.15;
  /// Edge (m) of the grid cells listing nearby triangles: smaller is faster to query and
  /// larger in memory.
  double cell_size_m = 0.5;

  bool IsValid(std::string* why) const;
};

class StructureFilter {
 public:
  /// Copies what it needs from `mesh` (it may go away). Throws std::invalid_argument for
  /// invalid options or a non-finite ground height.
  StructureFilter(const geometry::TriangleMesh& mesh, double ground_z,
                  const StructureFilterOptions& options = {});
  ~StructureFilter();
  StructureFilter(StructureFilter&&) noexcept;
  StructureFilter& operator=(StructureFilter&&) noexcept;

  const StructureFilterOptions& options() const { return options_; }
  double ground_z() const { return ground_z_; }

  enum class Label : uint8_t { kUnknown, kStructure, kGround };
  /// Ground first (the cheaper test), then the structure. Thread-safe.
  Label Classify(const geometry::Vec3& p) const;
  /// Distance from p to the nearest triangle when it is ≤ tolerance_m, otherwise any value
  /// above tolerance_m (the grid does not look further).
  double NearStructureDistance(const geometry::Vec3& p) const;

  /// Grid cells stored and triangle references in them (memory: about 16 B per reference).
  size_t cells() const;
  size_t references() const;

 private:
  class Impl;
  StructureFilterOptions options_;
  double ground_z_ = 0.0;
  std::unique_ptr<Impl> impl_;
};

}  // namespace insp::perception
