// The built-in airliner: closed parts (lofted fuselage, NACA-section wing, tailplane, fin and
// pylons, nacelles of revolution) unioned with CGAL corefinement. The only CGAL corefinement
// translation unit of the project.
//
// Frame (ENU metres): nose towards +x, left wing towards +y, up +z, ground at z = 0; the aircraft
// is centred on x = y = 0. Proportions follow an A320: 37.6 m long, 34.1 m span, ~12 m tall.
#include "aircraft_mesh.h"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/connected_components.h>
#include <CGAL/Polygon_mesh_processing/corefinement.h>
#include <CGAL/Polygon_mesh_processing/orientation.h>
#include <CGAL/Polygon_mesh_processing/self_intersections.h>
#include <CGAL/Polygon_mesh_processing/triangulate_faces.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/boost/graph/helpers.h>
#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <numbers>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace insp::geometry::internal {
namespace {

namespace PMP = CGAL::Polygon_mesh_processing;
using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = Kernel::Point_3;
using SurfaceMesh = CGAL::Surface_mesh<Point>;
using Ring = std::vector<Vec3>;  // one closed cross-section of a lofted part

constexpr double kDegree = std::numbers::pi / 180.0;

// ---- Fuselage: elliptic cross-sections along x, circular in the cabin ---------------------------
constexpr double kNoseX = 18.8;              // nose tip (an apex)
constexpr double kTailX = -18.8;             // end of the tail cone (small flat APU-exhaust cap)
constexpr double kFuselageRadius = 1.98;     // cabin cross-section
constexpr double kAxisZ = 4.15;              // cabin axis height: belly 2.17 m above the ground
constexpr double kNoseTipZ = kAxisZ - 0.75;  // the nose droops below the axis
// Distances from the nose tip at which the crown (windscreen), the belly and the sides reach the
// cabin section; each follows a quarter ellipse, so the nose is rounded.
constexpr double kNoseCrownLength = 6.0;
constexpr double kNoseBellyLength = 3.5;
constexpr double kNoseSideLength = 4.5;
constexpr double kCrownDropStartX = -12.5;   // the crown line descends aft of here ...
constexpr double kCrownDrop = 0.7;           // ... by this much at the tail end
constexpr double kUpsweepStartX = -6.5;      // the belly line rises aft of here (tail upsweep)
constexpr double kTailNarrowStartX = -8.0;   // the sides narrow aft of here
constexpr double kTailEndHalfHeight = 0.35;  // cross-section at the tail end
constexpr double kTailEndHalfWidth = 0.30;
constexpr double kTailCutX = -10.5;      // flat cap of the aircraft-tail scene, ahead of the fin
constexpr int kFuselageRingPoints = 64;  // around each cross-section
constexpr double kFuselageStationSpacing = 0.35;
constexpr int kNoseStations = 20;  // quadratic spacing, dense at the tip

// ---- Wing: tip to tip through the fuselage, swept, tapered, with dihedral; trailing-edge kink ---
constexpr double kWingRootLeadingEdgeX = 6.0;  // at y = 0, inside the fuselage
constexpr double kWingSweep = 25.0 * kDegree;  // leading edge
constexpr double kWingRootChord = 6.8;         // at y = 0
constexpr double kWingKinkY = 6.2;  // trailing-edge kink (inboard trailing edge ~unswept)
constexpr double kWingKinkChord = 4.2;
constexpr double kWingSemiSpan = 17.05;
constexpr double kWingTipChord = 1.5;
constexpr double kWingRootZ = kAxisZ - 1.15;  // chord plane at y = 0: a low wing
constexpr double kWingDihedral = 5.0 * kDegree;
constexpr double kWingRootThickness = 0.14;  // thickness / chord, linear to the tip
constexpr double kWingTipThickness = 0.11;
constexpr int kWingAirfoilPoints = 32;  // per surface (upper, lower)
constexpr double kWingStationSpacing = 0.6;

// ---- Horizontal tailplane: tip to tip through the tail cone ----------------------------------
constexpr double kTailplaneRootLeadingEdgeX = -13.9;
constexpr double kTailplaneSweep = 29.0 * kDegree;
constexpr double kTailplaneRootChord = 3.7;
constexpr double kTailplaneTipChord = 1.3;
constexpr double kTailplaneSemiSpan = 6.2;
constexpr double kTailplaneRootZ = kAxisZ + 0.8;
constexpr double kTailplaneDihedral = 6.0 * kDegree;
constexpr double kTailplaneRootThickness = 0.12;
constexpr double kTailplaneTipThickness = 0.10;
constexpr int kTailplaneAirfoilPoints = 24;
constexpr double kTailplaneStationSpacing = 0.5;

// ---- Vertical fin: root buried in the tail cone above the tailplane ---------------------------
constexpr double kFinRootZ = kAxisZ + 1.2;  // 0.15 m above the tailplane's upper surface
constexpr double kFinTipZ = 11.95;
constexpr double kFinRootLeadingEdgeX = -11.6;
constexpr double kFinSweep = 36.0 * kDegree;
constexpr double kFinRootChord = 5.6;
constexpr double kFinTipChord = 1.9;
constexpr double kFinRootThickness = 0.12;
constexpr double kFinTipThickness = 0.10;
constexpr int kFinAirfoilPoints = 24;
constexpr double kFinStationSpacing = 0.5;

// ---- Engines: nacelles of revolution ahead of and below the leading edge, on pylons -----------
constexpr double kNacelleY = 5.75;          // |y| of the nacelle axis
constexpr double kNacelleAxisZ = 2.3;       // nacelle bottoms 1.3 m above the ground
constexpr double kNacelleFrontX = 7.1;      // closed inlet face
constexpr double kNacelleLipRadius = 0.93;  // the inlet is a blunt quarter-ellipse dome ...
constexpr double kNacelleLipLength = 0.25;  // ... this long
constexpr double kNacelleMaxRadius = 1.0;   // reached this far behind the inlet:
constexpr double kNacelleMaxRadiusAt = 1.3;
constexpr double kNacelleNozzleAt = 3.6;  // fan nozzle: the cowl ends in a step ...
constexpr double kNacelleNozzleRadius = 0.68;
constexpr double kNacellePlugRadius = 0.45;  // ... to the exhaust plug, a cone ...
constexpr double kNacelleLength = 4.3;       // ... ending in an apex this far behind the inlet
constexpr int kNacelleRingPoints = 40;
constexpr double kNacelleStationSpacing = 0.2;
// The pylon is a thin vertical airfoil slab from inside the nacelle (bottom section) up to the
// wing's chord plane (top section, at 8-68 % of the local wing chord, inside the wing).
constexpr double kPylonBottomZ = kNacelleAxisZ + 0.55;
constexpr double kPylonBottomLeadingEdgeX = kNacelleFrontX - 0.9;
constexpr double kPylonBottomChord = 2.4;
constexpr double kPylonTopLeadingEdgeBehindWing = 0.35;  // behind the wing's leading edge
constexpr double kPylonTopChord = 2.6;
constexpr double kPylonHalfThickness = 0.16;
constexpr int kPylonAirfoilPoints = 16;
constexpr int kPylonStations = 5;

// Quarter ellipse from 0 at t = 0 to 1 (with zero slope) at t >= 1: the rounded nose profile.
double QuarterEllipse(double t) { return t >= 1.0 ? 1.0 : std::sqrt(t * (2.0 - t)); }

// Smooth blend from a (t <= 0) to b (t >= 1) with zero slope at both ends.
double Blend(double a, double b, double t) {
  const double s = std::clamp(t, 0.0, 1.0);
  return a + (b - a) * (0.5 - 0.5 * std::cos(std::numbers::pi * s));
}

// n + 1 values from a to b evenly spaced, with n the smallest count giving steps <= max_step.
std::vector<double> Stations(double a, double b, double max_step) {
  const int n = std::max(1, static_cast<int>(std::ceil(std::abs(b - a) / max_step - 1e-9)));
  std::vector<double> values;
  for (int i = 0; i < n; ++i) values.push_back(a + (b - a) * i / n);
  values.push_back(b);  // exactly, so that joined pieces share their end points
  return values;
}

// Concatenates station lists that share their end points.
std::vector<double> Join(std::initializer_list<std::vector<double>> pieces) {
  std::vector<double> values;
  for (const std::vector<double>& piece : pieces) {
    for (double v : piece) {
      if (values.empty() || v != values.back()) values.push_back(v);
    }
  }
  return values;
}

// ---- Closed parts --------------------------------------------------------------------------

// A closed surface through `rings` (same point count, consecutive rings joined by quads split into
// two triangles); each end is closed by a fan to its apex if given, otherwise to the ring's
// centroid (a flat cap for a planar ring). Oriented outwards whatever the rings' direction.
SurfaceMesh Loft(const std::vector<Ring>& rings, const std::optional<Vec3>& first_apex,
                 const std::optional<Vec3>& last_apex, const std::string& name) {
  SurfaceMesh mesh;
  const size_t n = rings.front().size();
  std::vector<std::vector<SurfaceMesh::Vertex_index>> ids;
  for (const Ring& ring : rings) {
    ids.emplace_back();
    for (const Vec3& p : ring) ids.back().push_back(mesh.add_vertex(Point(p.x(), p.y(), p.z())));
  }
  auto cap_centre = [&](const Ring& ring, const std::optional<Vec3>& apex) {
    Vec3 c = Vec3::Zero();
    for (const Vec3& p : ring) c += p;
    c = apex ? *apex : Vec3(c / static_cast<double>(ring.size()));
    return mesh.add_vertex(Point(c.x(), c.y(), c.z()));
  };
  const auto first = cap_centre(rings.front(), first_apex);
  const auto last = cap_centre(rings.back(), last_apex);
  bool ok = true;
  for (size_t j = 0; j < n; ++j) {
    const size_t k = (j + 1) % n;
    for (size_t i = 0; i + 1 < rings.size(); ++i) {
      ok &= mesh.add_face(ids[i][j], ids[i][k], ids[i + 1][k]) != SurfaceMesh::null_face();
      ok &= mesh.add_face(ids[i][j], ids[i + 1][k], ids[i + 1][j]) != SurfaceMesh::null_face();
    }
    ok &= mesh.add_face(first, ids.front()[k], ids.front()[j]) != SurfaceMesh::null_face();
    ok &= mesh.add_face(last, ids.back()[j], ids.back()[k]) != SurfaceMesh::null_face();
  }
  if (!ok || !CGAL::is_closed(mesh)) {
    throw std::runtime_error("aircraft mesh: the " + name + " is not a closed manifold surface");
  }
  if (!PMP::is_outward_oriented(mesh)) PMP::reverse_face_orientations(mesh);
  return mesh;
}

// Symmetric 4-digit NACA section with a closed trailing edge, for a thickness of 1 (scale v by
// thickness x chord): 2n points (u, v), u in [0, 1] from the leading edge, cosine-spaced; upper
// surface from the trailing edge to the leading edge, then the lower surface back.
std::vector<Eigen::Vector2d> Airfoil(int n) {
  auto half_thickness = [](double u) {
    return 5.0 * (0.2969 * std::sqrt(u) - 0.1260 * u - 0.3516 * u * u + 0.2843 * u * u * u -
                  0.1036 * u * u * u * u);
  };
  std::vector<Eigen::Vector2d> points;
  for (int k = n; k >= 0; --k) {
    const double u = 0.5 - 0.5 * std::cos(std::numbers::pi * k / n);
    points.emplace_back(u, k == n ? 0.0 : half_thickness(u));
  }
  for (int k = 1; k < n; ++k) {
    const double u = 0.5 - 0.5 * std::cos(std::numbers::pi * k / n);
    points.emplace_back(u, -half_thickness(u));
  }
  return points;
}

// One chordwise section of a lifting surface; the chord runs from the leading edge towards -x.
struct Section {
  double leading_edge_x;
  double chord;
  double thickness;  // thickness / chord
};

// A horizontal lifting surface (wing, tailplane) from tip to tip through y = 0, capped at the
// tips; `section(y)` gives the planform and `chord_plane_z(y)` the dihedral.
template <typename SectionAt, typename ZAt>
SurfaceMesh HorizontalSurface(const std::vector<double>& ys, int airfoil_points, SectionAt section,
                              ZAt chord_plane_z, const std::string& name) {
  const std::vector<Eigen::Vector2d> airfoil = Airfoil(airfoil_points);
  std::vector<Ring> rings;
  for (double y : ys) {
    const Section s = section(y);
    Ring& ring = rings.emplace_back();
    for (const Eigen::Vector2d& p : airfoil) {
      ring.emplace_back(s.leading_edge_x - p.x() * s.chord, y,
                        chord_plane_z(y) + p.y() * s.thickness * s.chord);
    }
  }
  return Loft(rings, std::nullopt, std::nullopt, name);
}

// A vertical lifting surface (fin, pylon) in the plane y = y0, sections at heights `zs`.
template <typename SectionAt>
SurfaceMesh VerticalSurface(const std::vector<double>& zs, double y0, int airfoil_points,
                            SectionAt section, const std::string& name) {
  const std::vector<Eigen::Vector2d> airfoil = Airfoil(airfoil_points);
  std::vector<Ring> rings;
  for (double z : zs) {
    const Section s = section(z);
    Ring& ring = rings.emplace_back();
    for (const Eigen::Vector2d& p : airfoil) {
      ring.emplace_back(s.leading_edge_x - p.x() * s.chord, y0 + p.y() * s.thickness * s.chord, z);
    }
  }
  return Loft(rings, std::nullopt, std::nullopt, name);
}

// Fuselage cross-section at x: crown and belly heights and half width (an ellipse between them).
struct FuselageSection {
  double crown_z, belly_z, half_width;
};

FuselageSection FuselageSectionAt(double x) {
  const double s = kNoseX - x;  // distance from the nose tip
  FuselageSection f;
  f.crown_z =
      kNoseTipZ + (kAxisZ + kFuselageRadius - kNoseTipZ) * QuarterEllipse(s / kNoseCrownLength);
  f.belly_z =
      kNoseTipZ - (kNoseTipZ - kAxisZ + kFuselageRadius) * QuarterEllipse(s / kNoseBellyLength);
  f.half_width = kFuselageRadius * QuarterEllipse(s / kNoseSideLength);
  // Tail cone: each line departs from the cabin with zero slope (power > 1) and reaches the
  // tail-end section at x = kTailX.
  auto aft = [](double at, double start, double power) {
    return at >= start ? 0.0 : std::pow((start - at) / (start - kTailX), power);
  };
  const double crown_end = kAxisZ + kFuselageRadius - kCrownDrop;
  const double belly_end = crown_end - 2.0 * kTailEndHalfHeight;
  f.crown_z -= kCrownDrop * aft(x, kCrownDropStartX, 1.5);
  f.belly_z += (belly_end - (kAxisZ - kFuselageRadius)) * aft(x, kUpsweepStartX, 1.3);
  f.half_width -= (kFuselageRadius - kTailEndHalfWidth) * aft(x, kTailNarrowStartX, 1.4);
  return f;
}

// Fuselage between x_from and x_to with flat caps, except an apex at the nose when x_to reaches it.
// Both scenes use the same stations (x_from, x_to are among them), so that the tail's surface is
// exactly the aircraft's.
SurfaceMesh Fuselage(double x_from, double x_to, const std::string& name) {
  const double nose_start = kNoseX - kNoseCrownLength;
  std::vector<double> stations = Join({Stations(kTailX, kTailCutX, kFuselageStationSpacing),
                                       Stations(kTailCutX, nose_start, kFuselageStationSpacing)});
  for (int k = kNoseStations - 1; k >= 1; --k) {
    const double t = static_cast<double>(k) / kNoseStations;
    stations.push_back(kNoseX - kNoseCrownLength * t * t);
  }
  std::vector<Ring> rings;
  for (double x : stations) {
    if (x < x_from || x > x_to) continue;
    const FuselageSection f = FuselageSectionAt(x);
    const double centre_z = 0.5 * (f.crown_z + f.belly_z);
    const double half_height = 0.5 * (f.crown_z - f.belly_z);
    Ring& ring = rings.emplace_back();
    for (int j = 0; j < kFuselageRingPoints; ++j) {
      const double a = 2.0 * std::numbers::pi * j / kFuselageRingPoints;
      ring.emplace_back(x, f.half_width * std::sin(a), centre_z + half_height * std::cos(a));
    }
  }
  const std::optional<Vec3> nose =
      x_to >= kNoseX ? std::optional<Vec3>(Vec3(kNoseX, 0.0, kNoseTipZ)) : std::nullopt;
  return Loft(rings, std::nullopt, nose, name);
}

SurfaceMesh Wing() {
  const double tan_sweep = std::tan(kWingSweep);
  auto section = [&](double y) {
    const double a = std::abs(y);
    const double chord = a <= kWingKinkY
                             ? kWingRootChord + (kWingKinkChord - kWingRootChord) * a / kWingKinkY
                             : kWingKinkChord + (kWingTipChord - kWingKinkChord) *
                                                    (a - kWingKinkY) / (kWingSemiSpan - kWingKinkY);
    const double thickness =
        kWingRootThickness + (kWingTipThickness - kWingRootThickness) * a / kWingSemiSpan;
    return Section{kWingRootLeadingEdgeX - a * tan_sweep, chord, thickness};
  };
  auto chord_plane_z = [](double y) { return kWingRootZ + std::abs(y) * std::tan(kWingDihedral); };
  const std::vector<double> ys = Join({Stations(-kWingSemiSpan, -kWingKinkY, kWingStationSpacing),
                                       Stations(-kWingKinkY, 0.0, kWingStationSpacing),
                                       Stations(0.0, kWingKinkY, kWingStationSpacing),
                                       Stations(kWingKinkY, kWingSemiSpan, kWingStationSpacing)});
  return HorizontalSurface(ys, kWingAirfoilPoints, section, chord_plane_z, "wing");
}

// The wing's leading edge x and chord plane z at span station y (for placing the pylons).
double WingLeadingEdgeX(double y) {
  return kWingRootLeadingEdgeX - std::abs(y) * std::tan(kWingSweep);
}
double WingChordPlaneZ(double y) { return kWingRootZ + std::abs(y) * std::tan(kWingDihedral); }

SurfaceMesh Tailplane() {
  auto section = [](double y) {
    const double t = std::abs(y) / kTailplaneSemiSpan;
    return Section{
        kTailplaneRootLeadingEdgeX - std::abs(y) * std::tan(kTailplaneSweep),
        kTailplaneRootChord + (kTailplaneTipChord - kTailplaneRootChord) * t,
        kTailplaneRootThickness + (kTailplaneTipThickness - kTailplaneRootThickness) * t};
  };
  auto chord_plane_z = [](double y) {
    return kTailplaneRootZ + std::abs(y) * std::tan(kTailplaneDihedral);
  };
  const std::vector<double> ys =
      Join({Stations(-kTailplaneSemiSpan, 0.0, kTailplaneStationSpacing),
            Stations(0.0, kTailplaneSemiSpan, kTailplaneStationSpacing)});
  return HorizontalSurface(ys, kTailplaneAirfoilPoints, section, chord_plane_z, "tailplane");
}

SurfaceMesh Fin() {
  auto section = [](double z) {
    const double t = (z - kFinRootZ) / (kFinTipZ - kFinRootZ);
    return Section{kFinRootLeadingEdgeX - (z - kFinRootZ) * std::tan(kFinSweep),
                   kFinRootChord + (kFinTipChord - kFinRootChord) * t,
                   kFinRootThickness + (kFinTipThickness - kFinRootThickness) * t};
  };
  return VerticalSurface(Stations(kFinRootZ, kFinTipZ, kFinStationSpacing), 0.0, kFinAirfoilPoints,
                         section, "fin");
}

// Nacelle radius at distance s behind the inlet face (the cowl; the plug is handled separately).
double NacelleRadius(double s) {
  if (s <= kNacelleLipLength) return kNacelleLipRadius * QuarterEllipse(s / kNacelleLipLength);
  if (s <= kNacelleMaxRadiusAt) {
    return Blend(kNacelleLipRadius, kNacelleMaxRadius,
                 (s - kNacelleLipLength) / (kNacelleMaxRadiusAt - kNacelleLipLength));
  }
  return Blend(kNacelleMaxRadius, kNacelleNozzleRadius,
               (s - kNacelleMaxRadiusAt) / (kNacelleNozzleAt - kNacelleMaxRadiusAt));
}

// A nacelle (axis parallel to x at y) with its pylon, as one closed part.
SurfaceMesh Engine(double y) {
  // Profile stations: dense in the inlet dome, even along the cowl, then the plug cone.
  std::vector<std::pair<double, double>> profile;  // (s, radius)
  for (int k = 1; k <= 6; ++k) {
    const double s = kNacelleLipLength * (k / 6.0) * (k / 6.0);
    profile.emplace_back(s, NacelleRadius(s));
  }
  for (double s : Stations(kNacelleLipLength, kNacelleNozzleAt, kNacelleStationSpacing)) {
    if (s > kNacelleLipLength) profile.emplace_back(s, NacelleRadius(s));
  }
  for (double s : Stations(kNacelleNozzleAt, kNacelleLength, kNacelleStationSpacing)) {
    if (s < kNacelleLength) {
      profile.emplace_back(
          s, kNacellePlugRadius * (kNacelleLength - s) / (kNacelleLength - kNacelleNozzleAt));
    }
  }
  std::vector<Ring> rings;
  for (const auto& [s, r] : profile) {
    Ring& ring = rings.emplace_back();
    for (int j = 0; j < kNacelleRingPoints; ++j) {
      const double a = 2.0 * std::numbers::pi * j / kNacelleRingPoints;
      ring.emplace_back(kNacelleFrontX - s, y + r * std::sin(a), kNacelleAxisZ + r * std::cos(a));
    }
  }
  SurfaceMesh nacelle = Loft(rings, Vec3(kNacelleFrontX, y, kNacelleAxisZ),
                             Vec3(kNacelleFrontX - kNacelleLength, y, kNacelleAxisZ), "nacelle");

  const double top_z = WingChordPlaneZ(y);
  const double top_leading_edge_x = WingLeadingEdgeX(y) - kPylonTopLeadingEdgeBehindWing;
  auto section = [&](double z) {
    const double t = (z - kPylonBottomZ) / (top_z - kPylonBottomZ);
    const double chord = kPylonBottomChord + (kPylonTopChord - kPylonBottomChord) * t;
    return Section{kPylonBottomLeadingEdgeX + (top_leading_edge_x - kPylonBottomLeadingEdgeX) * t,
                   chord, 2.0 * kPylonHalfThickness / chord};
  };
  SurfaceMesh pylon =
      VerticalSurface(Stations(kPylonBottomZ, top_z, (top_z - kPylonBottomZ) / kPylonStations), y,
                      kPylonAirfoilPoints, section, "pylon");
  if (!PMP::corefine_and_compute_union(nacelle, pylon, nacelle)) {
    throw std::runtime_error("aircraft mesh: CGAL union of a nacelle and its pylon failed");
  }
  return nacelle;
}

// body := union of body and part (corefinement modifies both).
void Unite(SurfaceMesh& body, SurfaceMesh part, const std::string& name) {
  if (!PMP::corefine_and_compute_union(body, part, body)) {
    throw std::runtime_error("aircraft mesh: CGAL union with the " + name +
                             " failed (the output would not be manifold)");
  }
}

// Throws unless `mesh` is one closed, outward-oriented solid without self-intersections, then
// converts it to a TriangleMesh with vertices in lexicographic (x, y, z) order and sorted faces,
// so that the output does not depend on CGAL's internal element order.
TriangleMesh ToTriangleMesh(SurfaceMesh& mesh, const std::string& name) {
  if (!CGAL::is_triangle_mesh(mesh)) PMP::triangulate_faces(mesh);
  const std::string what = "aircraft mesh: the " + name;
  if (!CGAL::is_closed(mesh)) throw std::runtime_error(what + " is not closed");
  if (PMP::does_self_intersect(mesh)) throw std::runtime_error(what + " self-intersects");
  if (!PMP::is_outward_oriented(mesh)) throw std::runtime_error(what + " is not oriented outwards");
  auto component =
      mesh.add_property_map<SurfaceMesh::Face_index, std::size_t>("f:component", 0).first;
  const std::size_t components = PMP::connected_components(mesh, component);
  mesh.remove_property_map(component);
  if (components != 1) {
    throw std::runtime_error(what + " has " + std::to_string(components) +
                             " connected components instead of 1");
  }

  std::vector<SurfaceMesh::Vertex_index> order(mesh.vertices().begin(), mesh.vertices().end());
  std::stable_sort(order.begin(), order.end(),
                   [&](auto a, auto b) { return mesh.point(a) < mesh.point(b); });
  std::vector<int> index(mesh.num_vertices(), -1);
  std::vector<Vec3> vertices;
  vertices.reserve(order.size());
  for (SurfaceMesh::Vertex_index v : order) {
    index[v.idx()] = static_cast<int>(vertices.size());
    const Point& p = mesh.point(v);
    vertices.emplace_back(p.x(), p.y(), p.z());
  }
  std::vector<Face> faces;
  faces.reserve(mesh.number_of_faces());
  for (SurfaceMesh::Face_index f : mesh.faces()) {
    Face face;
    int k = 0;
    for (SurfaceMesh::Vertex_index v : CGAL::vertices_around_face(mesh.halfedge(f), mesh)) {
      face[static_cast<size_t>(k++)] = index[v.idx()];
    }
    // Start at the smallest index (a rotation keeps the orientation).
    std::rotate(face.begin(), std::min_element(face.begin(), face.end()), face.end());
    faces.push_back(face);
  }
  std::sort(faces.begin(), faces.end());
  return TriangleMesh(std::move(vertices), std::move(faces));
}

}  // namespace

TriangleMesh BuildAircraftMesh() {
  SurfaceMesh body = Fuselage(kTailX, kNoseX, "fuselage");
  Unite(body, Wing(), "wing");
  Unite(body, Tailplane(), "tailplane");
  Unite(body, Fin(), "fin");
  Unite(body, Engine(kNacelleY), "left engine");
  Unite(body, Engine(-kNacelleY), "right engine");
  return ToTriangleMesh(body, "aircraft");
}

TriangleMesh BuildAircraftTailMesh() {
  SurfaceMesh body = Fuselage(kTailX, kTailCutX, "aft fuselage");
  Unite(body, Tailplane(), "tailplane");
  Unite(body, Fin(), "fin");
  return ToTriangleMesh(body, "aircraft tail");
}

}  // namespace insp::geometry::internal
