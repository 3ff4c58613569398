// The CGAL Polygon Mesh Processing part of the geometry core (one heavy translation unit).
#include "insp/geometry/mesh_repair.h"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/connected_components.h>
#include <CGAL/Polygon_mesh_processing/manifoldness.h>
#include <CGAL/Polygon_mesh_processing/orient_polygon_soup.h>
#include <CGAL/Polygon_mesh_processing/orientation.h>
#include <CGAL/Polygon_mesh_processing/polygon_soup_to_polygon_mesh.h>
#include <CGAL/Polygon_mesh_processing/repair_degeneracies.h>
#include <CGAL/Polygon_mesh_processing/repair_polygon_soup.h>
#include <CGAL/Polygon_mesh_processing/self_intersections.h>
#include <CGAL/Polygon_mesh_processing/stitch_borders.h>
#include <CGAL/Polygon_mesh_processing/triangulate_hole.h>
#include <CGAL/Surface_mesh.h>
#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>

#include "insp/geometry/mesh_index.h"

namespace insp::geometry {
namespace {

namespace PMP = CGAL::Polygon_mesh_processing;
using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = Kernel::Point_3;
using SurfaceMesh = CGAL::Surface_mesh<Point>;
using FaceIndex = SurfaceMesh::Face_index;
using HalfedgeIndex = SurfaceMesh::Halfedge_index;

Vec3 ToVec(const Point& p) { return Vec3(p.x(), p.y(), p.z()); }

// Edge statistics of a soup: boundary (1 face) and non-manifold (3+ faces) edges.
void CountSoupEdges(const TriangleMesh& soup, MeshReport* report) {
  std::map<std::pair<int, int>, int> uses;
  std::map<std::array<int, 3>, int> seen;
  for (size_t f = 0; f < soup.faces().size(); ++f) {
    const Face& face = soup.faces()[f];
    const Triangle& t = soup.triangles()[f];
    const bool repeated = face[0] == face[1] || face[1] == face[2] || face[0] == face[2];
    if (repeated || IsDegenerate(t)) {
      ++report->degenerate_faces;
      continue;
    }
    std::array<int, 3> key = face;
    std::sort(key.begin(), key.end());
    if (seen[key]++ > 0) {
      ++report->duplicate_faces;
      continue;
    }
    for (int k = 0; k < 3; ++k) {
      int a = face[static_cast<size_t>(k)], b = face[static_cast<size_t>((k + 1) % 3)];
      if (a > b) std::swap(a, b);
      ++uses[{a, b}];
    }
  }
  for (const auto& [edge, count] : uses) {
    if (count == 1) ++report->boundary_edges;
    if (count > 2) ++report->non_manifold_edges;
  }
}

// Border cycles of the mesh, one representative halfedge each, in a deterministic order.
std::vector<HalfedgeIndex> BorderCycles(const SurfaceMesh& mesh) {
  std::vector<HalfedgeIndex> cycles;
  std::vector<bool> visited(mesh.num_halfedges(), false);  // indices include removed ones
  for (HalfedgeIndex h : mesh.halfedges()) {
    if (!mesh.is_border(h) || visited[h.idx()]) continue;
    cycles.push_back(h);
    HalfedgeIndex g = h;
    do {
      visited[g.idx()] = true;
      g = mesh.next(g);
    } while (g != h);
  }
  return cycles;
}

// Number of edges of the border cycle through h and the area it spans (the norm of its
// vector area ½ Σ p_i × p_{i+1}: exact for a planar hole, a lower bound otherwise).
int CycleLength(const SurfaceMesh& mesh, HalfedgeIndex h, double* area) {
  int n = 0;
  Vec3 vector_area = Vec3::Zero();
  HalfedgeIndex g = h;
  do {
    vector_area += ToVec(mesh.point(mesh.source(g))).cross(ToVec(mesh.point(mesh.target(g))));
    ++n;
    g = mesh.next(g);
  } while (g != h);
  *area = 0.5 * vector_area.norm();
  return n;
}

// The three corners of a (triangular) face, in winding order.
std::array<Vec3, 3> FacePoints(const SurfaceMesh& mesh, FaceIndex f) {
  std::array<Vec3, 3> p;
  int k = 0;
  for (auto v : CGAL::vertices_around_face(mesh.halfedge(f), mesh)) {
    if (k < 3) p[static_cast<size_t>(k)] = ToVec(mesh.point(v));
    ++k;
  }
  return p;
}

double FaceSignedVolume(const SurfaceMesh& mesh, FaceIndex f) {
  const std::array<Vec3, 3> p = FacePoints(mesh, f);
  return p[0].dot(p[1].cross(p[2])) / 6.0;
}

// Twice-area normal (not normalised).
Vec3 FaceNormal(const SurfaceMesh& mesh, FaceIndex f) {
  const std::array<Vec3, 3> p = FacePoints(mesh, f);
  return (p[1] - p[0]).cross(p[2] - p[0]);
}

// Orients every component: closed ones to enclose positive volume, open ones to agree with
// the majority (by area) of the input's windings, so the file's "outside" is kept.
// `reference` maps a face to the input's normal of the same face (zero when unknown).
int OrientComponents(SurfaceMesh& mesh, const std::vector<Vec3>& reference) {
  auto component = mesh.add_property_map<FaceIndex, std::size_t>("f:component", 0).first;
  const std::size_t n = PMP::connected_components(mesh, component);
  std::vector<double> volume(n, 0.0), vote(n, 0.0);
  std::vector<bool> closed(n, true);
  for (FaceIndex f : mesh.faces()) {
    const std::size_t c = component[f];
    volume[c] += FaceSignedVolume(mesh, f);
    if (f.idx() < reference.size()) vote[c] += FaceNormal(mesh, f).dot(reference[f.idx()]);
    for (HalfedgeIndex h : CGAL::halfedges_around_face(mesh.halfedge(f), mesh)) {
      if (mesh.is_border(mesh.opposite(h))) closed[c] = false;
    }
  }
  int flipped = 0;
  for (std::size_t c = 0; c < n; ++c) {
    const bool flip = closed[c] ? volume[c] < 0.0 : vote[c] < 0.0;
    if (!flip) continue;
    std::vector<FaceIndex> faces;
    for (FaceIndex f : mesh.faces()) {
      if (component[f] == c) faces.push_back(f);
    }
    PMP::reverse_face_orientations(faces, mesh);
    flipped += static_cast<int>(faces.size());
  }
  mesh.remove_property_map(component);
  return flipped;
}

}  // namespace

bool RepairOptions::IsValid(std::string* why) const {
  if (max_hole_edges < 3) {
    *why = "max_hole_edges (" + std::to_string(max_hole_edges) + ") must be at least 3";
    return false;
  }
  if (!(max_hole_area_fraction > 0.0 && max_hole_area_fraction <= 1.0)) {
    *why =
        "max_hole_area_fraction (" + std::to_string(max_hole_area_fraction) + ") must be in (0, 1]";
    return false;
  }
  if (self_intersection_max_faces < 0) {
    *why = "self_intersection_max_faces must not be negative";
    return false;
  }
  return true;
}

std::string MeshReport::Summary() const {
  std::ostringstream out;
  if (cloud_points > 0) {
    out << "point cloud: " << cloud_points << " points (" << cloud_points_used
        << " after thinning), a surface of " << input_faces
        << " faces reconstructed through them (jet normals, MST orientation, advancing front)\n";
  }
  out << "input: " << input_vertices << " vertices, " << input_faces << " faces; "
      << degenerate_faces << " degenerate, " << duplicate_faces << " duplicate faces, "
      << boundary_edges << " boundary edges, " << non_manifold_edges << " non-manifold edges, "
      << holes << " holes\n";
  out << "repaired: " << duplicate_vertices_merged << " vertices merged, " << faces_removed
      << " faces removed, " << non_manifold_vertices_split << " non-manifold vertices split, "
      << borders_stitched << " border edges stitched, " << holes_filled << " holes filled (+"
      << faces_added << " faces), " << faces_reoriented << " faces reoriented\n";
  out << "result: " << vertices << " vertices, " << faces << " faces, " << components
      << " components (" << components_closed << " closed), " << (closed ? "closed" : "open")
      << ", " << (manifold ? "manifold" : "non-manifold") << ", "
      << (closed ? (outward_oriented ? "outward oriented" : "NOT outward oriented")
                 : "orientation: normals' side is outside")
      << ", self-intersections: "
      << (self_intersections < 0 ? std::string("not checked") : std::to_string(self_intersections));
  for (const std::string& w : warnings) out << "\nwarning: " << w;
  return out.str();
}

double SignedVolume(const TriangleMesh& mesh) {
  double v = 0.0;
  for (const Triangle& t : mesh.triangles()) v += t.a.dot(t.b.cross(t.c)) / 6.0;
  return v;
}

RepairedMesh RepairMesh(const TriangleMesh& soup, const RepairOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("repair options: " + why);
  RepairedMesh result;
  MeshReport& report = result.report;
  report.input_vertices = soup.num_vertices();
  report.input_faces = soup.num_triangles();
  CountSoupEdges(soup, &report);

  std::vector<Point> points;
  points.reserve(soup.vertices().size());
  for (const Vec3& v : soup.vertices()) points.emplace_back(v.x(), v.y(), v.z());
  std::vector<std::vector<std::size_t>> polygons;
  for (size_t f = 0; f < soup.faces().size(); ++f) {
    // Collinear faces carry no surface and confuse orientation: drop them here.
    if (IsDegenerate(soup.triangles()[f])) continue;
    const Face& face = soup.faces()[f];
    polygons.push_back({static_cast<std::size_t>(face[0]), static_cast<std::size_t>(face[1]),
                        static_cast<std::size_t>(face[2])});
  }
  const std::size_t points_before = points.size();
  PMP::repair_polygon_soup(points, polygons);
  report.duplicate_vertices_merged = static_cast<int>(points_before - points.size());
  report.faces_removed = report.input_faces - static_cast<int>(polygons.size());
  if (polygons.empty()) {
    throw MeshLoadError("no usable faces: all " + std::to_string(report.input_faces) +
                        " faces are degenerate or duplicates");
  }
  // Input winding per polygon, to keep the file's notion of outside for open surfaces.
  std::vector<Vec3> reference;
  reference.reserve(polygons.size());
  for (const auto& poly : polygons) {
    const Vec3 a = ToVec(points[poly[0]]), b = ToVec(points[poly[1]]), c = ToVec(points[poly[2]]);
    reference.push_back((b - a).cross(c - a));
  }
  const std::size_t points_oriented = points.size();
  PMP::orient_polygon_soup(points, polygons);
  report.non_manifold_vertices_split = static_cast<int>(points.size() - points_oriented);
  if (polygons.size() != reference.size()) reference.clear();  // cannot map faces any more

  SurfaceMesh mesh;
  PMP::polygon_soup_to_polygon_mesh(points, polygons, mesh);

  if (options.stitch_borders) {
    report.borders_stitched = static_cast<int>(PMP::stitch_borders(mesh));
  }
  // Orient while faces still map to the input polygons (stitching keeps faces), then count
  // the faces whose winding differs from the file's, whoever flipped them.
  OrientComponents(mesh, reference);
  for (FaceIndex f : mesh.faces()) {
    if (f.idx() < reference.size() && FaceNormal(mesh, f).dot(reference[f.idx()]) < 0.0) {
      ++report.faces_reoriented;
    }
  }
  mesh.collect_garbage();  // stitching removed elements; later passes index by halfedge
  const std::vector<HalfedgeIndex> cycles = BorderCycles(mesh);
  report.holes = static_cast<int>(cycles.size());
  // A hole is judged against the piece it is in: a missing panel of a body is small next to
  // the body, while the rim of a stray sheet (a lone triangle, a wing modelled as one surface)
  // spans the whole sheet and must not be capped into a zero-volume shell.
  auto piece = mesh.add_property_map<FaceIndex, std::size_t>("f:hole_cc", 0).first;
  const std::size_t pieces = PMP::connected_components(mesh, piece);
  std::vector<double> piece_area(pieces, 0.0);
  for (FaceIndex f : mesh.faces()) piece_area[piece[f]] += 0.5 * FaceNormal(mesh, f).norm();
  if (options.fill_holes) {
    for (HalfedgeIndex h : cycles) {
      double hole_area = 0.0;
      const int length = CycleLength(mesh, h, &hole_area);
      const double area_of_piece = piece_area[piece[mesh.face(mesh.opposite(h))]];
      if (length > options.max_hole_edges ||
          hole_area > options.max_hole_area_fraction * area_of_piece) {
        continue;
      }
      std::vector<FaceIndex> added;
      PMP::triangulate_hole(mesh, h, std::back_inserter(added));
      if (!added.empty()) {
        ++report.holes_filled;
        report.faces_added += static_cast<int>(added.size());
      }
    }
  }
  mesh.remove_property_map(piece);
  // Stitching and filling can leave zero-area faces (collinear border points): remove them.
  PMP::remove_degenerate_faces(mesh);
  mesh.collect_garbage();
  // Stitching can pinch vertices; split them so the result is manifold.
  std::vector<HalfedgeIndex> pinched;
  PMP::non_manifold_vertices(mesh, std::back_inserter(pinched));
  if (!pinched.empty()) {
    report.non_manifold_vertices_split +=
        static_cast<int>(PMP::duplicate_non_manifold_vertices(mesh));
  }
  // Components that filling closed may enclose negative volume: orient those by volume.
  report.faces_reoriented += OrientComponents(mesh, {});
  mesh.collect_garbage();

  const std::vector<HalfedgeIndex> left = BorderCycles(mesh);
  report.holes_left = static_cast<int>(left.size());
  for (HalfedgeIndex h : mesh.halfedges()) {
    if (mesh.is_border(h)) ++report.boundary_edges_left;
  }
  report.closed = CGAL::is_closed(mesh);
  {
    std::vector<HalfedgeIndex> non_manifold;
    PMP::non_manifold_vertices(mesh, std::back_inserter(non_manifold));
    report.manifold = non_manifold.empty();
  }
  {
    auto component = mesh.add_property_map<FaceIndex, std::size_t>("f:cc", 0).first;
    report.components = static_cast<int>(PMP::connected_components(mesh, component));
    std::vector<bool> closed(static_cast<size_t>(report.components), true);
    for (HalfedgeIndex h : mesh.halfedges()) {
      if (mesh.is_border(h)) closed[component[mesh.face(mesh.opposite(h))]] = false;
    }
    report.components_closed = static_cast<int>(std::count(closed.begin(), closed.end(), true));
    mesh.remove_property_map(component);
  }
  if (report.closed) report.outward_oriented = PMP::is_outward_oriented(mesh);
  if (static_cast<int>(mesh.number_of_faces()) <= options.self_intersection_max_faces) {
    std::vector<std::pair<FaceIndex, FaceIndex>> pairs;
    PMP::self_intersections(mesh, std::back_inserter(pairs));
    report.self_intersections = static_cast<int>(pairs.size());
  }

  std::vector<Vec3> vertices;
  vertices.reserve(mesh.number_of_vertices());
  for (auto v : mesh.vertices()) vertices.push_back(ToVec(mesh.point(v)));
  std::vector<Face> faces;
  faces.reserve(mesh.number_of_faces());
  for (FaceIndex f : mesh.faces()) {
    Face face;
    int k = 0;
    for (auto v : CGAL::vertices_around_face(mesh.halfedge(f), mesh)) {
      if (k < 3) face[static_cast<size_t>(k)] = static_cast<int>(v.idx());
      ++k;
    }
    faces.push_back(face);
  }
  result.mesh = TriangleMesh(std::move(vertices), std::move(faces));
  report.vertices = result.mesh.num_vertices();
  report.faces = result.mesh.num_triangles();
  if (report.faces == 0) throw MeshLoadError("no usable faces remain after repair");
  for (int f = 0; f < report.faces; ++f) {
    if (IsDegenerate(result.mesh.triangle(f))) {
      throw MeshLoadError("repair left triangle " + std::to_string(f) + " degenerate at " +
                          ToString(result.mesh.triangle(f).centroid));
    }
  }

  if (!report.closed) {
    const int open = report.components - report.components_closed;
    report.warnings.push_back(
        "the mesh is not closed (" + std::to_string(report.holes_left) + " holes, " +
        std::to_string(report.boundary_edges_left) + " boundary edges left in " +
        std::to_string(open) + " of " + std::to_string(report.components) +
        " components): an open component is used as an open surface, its distances are "
        "unsigned in effect and the side its normals point to counts as outside; closed "
        "components keep their inside");
  } else if (!report.outward_oriented) {
    report.warnings.push_back("the closed mesh could not be oriented outward");
  }
  if (report.self_intersections > 0) {
    report.warnings.push_back(std::to_string(report.self_intersections) +
                              " pairs of faces intersect each other: inside tests near them "
                              "may be wrong");
  }
  if (report.components > 1) {
    report.warnings.push_back("the mesh has " + std::to_string(report.components) +
                              " separate components");
  }
  return result;
}

RepairedMesh LoadMesh(const std::string& path, const MeshLoadOptions& load_options,
                      const RepairOptions& repair_options) {
  MeshReadResult read = ReadMeshFile(path, load_options);
  RepairedMesh repaired;
  try {
    repaired = RepairMesh(read.soup, repair_options);
  } catch (const MeshLoadError& e) {
    throw MeshLoadError(path + ": " + e.what());
  }
  repaired.report.input_vertices = read.stats.input_vertices;
  repaired.report.duplicate_vertices_merged += read.stats.welded_vertices;
  repaired.report.cloud_points = read.stats.cloud_points;
  repaired.cloud_points = std::move(read.cloud_points);
  repaired.report.cloud_points_used = read.stats.cloud_points_used;
  if (read.stats.cloud_invalid_points > 0) {
    repaired.report.warnings.push_back(std::to_string(read.stats.cloud_invalid_points) +
                                       " points of the cloud with NaN or infinite coordinates "
                                       "were dropped");
  }
  if (read.stats.skipped_primitives > 0) {
    repaired.report.warnings.push_back(std::to_string(read.stats.skipped_primitives) +
                                       " points or lines in the file were ignored");
  }
  return repaired;
}

}  // namespace insp::geometry
