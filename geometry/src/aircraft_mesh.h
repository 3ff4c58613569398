// The built-in `aircraft` and `aircraft-tail` scenes (SPEC §5.1): a watertight airliner of
// realistic size generated in code and unioned with CGAL corefinement. CGAL stays in the .cc.
#pragma once

#include "insp/geometry/mesh.h"

namespace insp::geometry::internal {

/// A watertight single-aisle airliner (A320-like) in ENU metres, faces counter-clockwise seen
/// from outside. The nose points towards +x, the right wing towards -y, up is +z; the aircraft
/// is centred on x = y = 0 and stands on the ground z = 0 without landing gear:
///   ~37.6 m long (x in [-18.8, 18.8]), ~34.1 m span, ~12 m from the ground to the fin tip;
///   lowest point: the nacelle bottoms, ~1.3 m above the ground (fuselage belly ~2.2 m).
/// Parts: fuselage with a rounded nose and an upswept tail cone, low swept and tapered wings
/// with dihedral, two nacelles on pylons under the wings, vertical fin, horizontal tailplane.
/// About 31,000 triangles; deterministic (same vertices and faces in the same order every call).
/// Throws std::runtime_error if a CGAL union fails or the result is not a valid closed solid.
TriangleMesh BuildAircraftMesh();

/// The aircraft's tail in the same coordinates as BuildAircraftMesh(): the aft fuselage cut by a
/// flat closed cap at x = -10.5 m (ahead of the fin), the fin and the tailplane. Watertight,
/// about 7,400 triangles, deterministic. Throws as BuildAircraftMesh().
TriangleMesh BuildAircraftTailMesh();

}  // namespace insp::geometry::internal
