// Built-in scenes, generated in code and deterministic (SPEC §5.1): `cube`, `cube-clutter`,
// `aircraft`, `aircraft-tail`, `aircraft-clutter` (the thesis' experiments: ellipsoid
// obstacles), and with solid obstacles (World::solids, no ellipsoids): `cube-clutter-mesh`
// (cube-clutter's obstacles as boxes and cylinders) and `aircraft-hangar` (the aircraft with a
// stair truck, a tug, a work platform and three people).
#pragma once

#include <string>
#include <vector>

#include "insp/geometry/world.h"

namespace insp::geometry {

std::vector<std::string> BuiltinSceneNames();
bool IsBuiltinScene(const std::string& name);

/// Throws std::invalid_argument listing the known names for an unknown one.
World MakeBuiltinScene(const std::string& name);

/// An axis-aligned cube [min, min + size]³ with each face split into n×n squares of two
/// triangles (the thesis' cube, Fig. 6-1: size 5 m, n = 4, 32 triangles per face).
TriangleMesh MakeCubeMesh(const Vec3& min_corner, double size, int n);

}  // namespace insp::geometry
