#include "insp/geometry/point_cloud.h"

#include <CGAL/Advancing_front_surface_reconstruction.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/IO/read_ply_points.h>
#include <CGAL/compute_average_spacing.h>
#include <CGAL/grid_simplify_point_set.h>
#include <CGAL/jet_estimate_normals.h>
#include <CGAL/mst_orient_normals.h>
#include <CGAL/property_map.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "insp/geometry/mesh_io.h"

namespace insp::geometry {

namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = K::Point_3;
using Vector = K::Vector_3;
using PointWithNormal = std::pair<Point, Vector>;

std::string Extension(const std::string& path) {
  std::string e = std::filesystem::path(path).extension().string();
  if (!e.empty() && e[0] == '.') e.erase(0, 1);
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return std::tolower(c); });
  return e;
}

[[noreturn]] void Fail(const std::string& path, const std::string& why) {
  throw MeshLoadError(path + ": " + why);
}

// The PLY header's face count (0 when it declares no face element); -1 when not a PLY header.
long PlyFaces(std::istream& in) {
  std::string line;
  if (!std::getline(in, line) || line.rfind("ply", 0) != 0) return -1;
  long faces = 0;
  for (int lines = 0; std::getline(in, line) && lines < 10000; ++lines) {
    std::istringstream s(line);
    std::string word, name;
    s >> word;
    if (word == "end_header") return faces;
    if (word == "element" && (s >> name) && name == "face") s >> faces;
  }
  return -1;
}

void Keep(double x, double y, double z, PointCloud* cloud) {
  if (std::isfinite(x) && std::isfinite(y) && std::isfinite(z)) {
    cloud->points.emplace_back(x, y, z);
  } else {
    ++cloud->invalid_points;
  }
}

// PCD (PCL's point cloud data), version 0.7 and earlier headers: FIELDS, SIZE, TYPE, COUNT,
// POINTS (or WIDTH × HEIGHT), DATA ascii | binary.
PointCloud ReadPcd(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) Fail(path, "cannot be opened");
  std::vector<std::string> fields, types;
  std::vector<int> sizes, counts;
  long width = -1, height = 1, points = -1;
  std::string data;
  std::string line;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    std::istringstream s(line);
    std::string key;
    s >> key;
    std::transform(key.begin(), key.end(), key.begin(), ::toupper);
    if (key == "FIELDS" || key == "COLUMNS") {
      for (std::string f; s >> f;) fields.push_back(f);
    } else if (key == "SIZE") {
      for (int v; s >> v;) sizes.push_back(v);
    } else if (key == "TYPE") {
      for (std::string t; s >> t;) types.push_back(t);
    } else if (key == "COUNT") {
      for (int v; s >> v;) counts.push_back(v);
    } else if (key == "WIDTH" || key == "HEIGHT" || key == "POINTS") {
      long v = -1;
      if (!(s >> v) || v < 0 || v > 1'000'000'000)
        Fail(path, "PCD header's " + key + " is not a count (line '" + line.substr(0, 60) + "')");
      (key == "WIDTH" ? width : key == "HEIGHT" ? height : points) = v;
    } else if (key == "DATA") {
      s >> data;
      break;
    } else if (key != "VERSION" && key != "VIEWPOINT") {
      Fail(path, "not a PCD header (line '" + line.substr(0, 60) + "')");
    }
  }
  if (data.empty()) Fail(path, "PCD header without a DATA line");
  if (points < 0 && width >= 0) {
    if (height > 0 && width > 1'000'000'000 / height)
      Fail(path, "PCD header's WIDTH × HEIGHT is beyond a billion points");
    points = width * height;
  }
  if (points < 0) Fail(path, "PCD header gives neither POINTS nor WIDTH");
  // Every point takes some bytes (ascii: "0 0 0\n"; binary: a record): a header claiming more
  // points than the file can hold is refused before anything is allocated for them.
  {
    std::error_code ec;
    const auto size = std::filesystem::file_size(path, ec);
    const long at_most = ec ? 0 : static_cast<long>(size) / 6;
    if (points > at_most) {
      Fail(path, "PCD header claims " + std::to_string(points) +
                     " points, the file holds at most " + std::to_string(at_most));
    }
  }
  if (counts.empty()) counts.assign(fields.size(), 1);
  if (sizes.size() != fields.size() || types.size() != fields.size() ||
      counts.size() != fields.size()) {
    Fail(path, "PCD header's FIELDS, SIZE, TYPE and COUNT do not have one entry each");
  }
  // Each field 1, 2, 4 or 8 bytes, 1 to 4096 values: records of at most 8 × 4096 × fields.
  if (fields.empty() || fields.size() > 1024) Fail(path, "PCD header's FIELDS: 1 to 1024 fields");
  for (size_t f = 0; f < fields.size(); ++f) {
    if (sizes[f] != 1 && sizes[f] != 2 && sizes[f] != 4 && sizes[f] != 8)
      Fail(path, "PCD field " + fields[f] + ": SIZE " + std::to_string(sizes[f]) + " is not 1, 2, 4 or 8");
    if (counts[f] < 1 || counts[f] > 4096)
      Fail(path, "PCD field " + fields[f] + ": COUNT " + std::to_string(counts[f]) + " is not 1..4096");
  }
  std::array<int, 3> column = {-1, -1, -1};  // index of x, y, z among the fields
  for (size_t f = 0; f < fields.size(); ++f) {
    for (int k = 0; k < 3; ++k) {
      if (fields[f] != std::string(1, static_cast<char>('x' + k))) continue;
      if (column[static_cast<size_t>(k)] >= 0) Fail(path, "PCD field " + fields[f] + " is given twice");
      if (counts[f] != 1) Fail(path, "PCD field " + fields[f] + " has COUNT " + std::to_string(counts[f]) + ", not 1");
      column[static_cast<size_t>(k)] = static_cast<int>(f);
    }
  }
  if (*std::min_element(column.begin(), column.end()) < 0)
    Fail(path, "PCD without x, y and z fields");
  PointCloud cloud;
  cloud.points.reserve(static_cast<size_t>(std::min<long>(points, 1'000'000)));
  if (data == "ascii") {
    // Per row: every field's COUNT values; x, y, z where their columns are.
    std::vector<int> value_index(fields.size());
    int per_row = 0;
    for (size_t f = 0; f < fields.size(); ++f) {
      value_index[f] = per_row;
      per_row += counts[f];
    }
    std::vector<double> row(static_cast<size_t>(per_row));
    for (long i = 0; i < points; ++i) {
      if (!std::getline(in, line)) {
        Fail(path, "PCD data ends after " + std::to_string(i) + " of " + std::to_string(points) +
                       " points");
      }
      std::istringstream s(line);
      for (int v = 0; v < per_row; ++v) {
        std::string token;
        if (!(s >> token)) Fail(path, "PCD row " + std::to_string(i) + " has too few values");
        char* end = nullptr;
        row[static_cast<size_t>(v)] = std::strtod(token.c_str(), &end);  // "nan" → NaN
        if (end == token.c_str() || *end != '\0')
          Fail(path, "PCD row " + std::to_string(i) + ": '" + token.substr(0, 30) + "' is not a number");
      }
      Keep(row[static_cast<size_t>(value_index[static_cast<size_t>(column[0])])],
           row[static_cast<size_t>(value_index[static_cast<size_t>(column[1])])],
           row[static_cast<size_t>(value_index[static_cast<size_t>(column[2])])], &cloud);
    }
  } else if (data == "binary") {
    std::vector<int> offset(fields.size());
    int stride = 0;
    for (size_t f = 0; f < fields.size(); ++f) {
      offset[f] = stride;
      stride += sizes[f] * counts[f];
    }
    for (const int c : column) {
      const size_t f = static_cast<size_t>(c);
      if (types[f] != "F" || (sizes[f] != 4 && sizes[f] != 8))
        Fail(path, "PCD field " + fields[f] + " is not a float (TYPE F, SIZE 4 or 8)");
    }
    std::error_code ec;
    const auto file_bytes = std::filesystem::file_size(path, ec);
    if (ec || static_cast<double>(points) * stride > static_cast<double>(file_bytes)) {
      Fail(path, "PCD header claims " + std::to_string(points) + " records of " +
                     std::to_string(stride) + " bytes, more than the file holds");
    }
    std::vector<char> record(static_cast<size_t>(stride));
    for (long i = 0; i < points; ++i) {
      if (!in.read(record.data(), stride)) {
        Fail(path, "PCD data ends after " + std::to_string(i) + " of " + std::to_string(points) +
                       " points");
      }
      std::array<double, 3> xyz;
      for (int k = 0; k < 3; ++k) {
        const size_t f = static_cast<size_t>(column[static_cast<size_t>(k)]);
        const char* at = record.data() + offset[f];
        if (sizes[f] == 4) {
          float v;
          std::memcpy(&v, at, 4);
          xyz[static_cast<size_t>(k)] = v;
        } else {
          std::memcpy(&xyz[static_cast<size_t>(k)], at, 8);
        }
      }
      Keep(xyz[0], xyz[1], xyz[2], &cloud);
    }
  } else if (data == "binary_compressed") {
    Fail(path, "PCD DATA binary_compressed is not supported (save it as binary or ascii)");
  } else {
    Fail(path, "PCD DATA '" + data + "' is not ascii or binary");
  }
  return cloud;
}

PointCloud ReadXyz(const std::string& path) {
  std::ifstream in(path);
  if (!in) Fail(path, "cannot be opened");
  PointCloud cloud;
  std::string line;
  for (long n = 1; std::getline(in, line); ++n) {
    const size_t start = line.find_first_not_of(" \t\r");
    if (start == std::string::npos || line[start] == '#') continue;
    std::istringstream s(line);
    std::array<std::string, 3> token;
    if (!(s >> token[0] >> token[1] >> token[2]))
      Fail(path, "line " + std::to_string(n) + " does not start with x y z");
    std::array<double, 3> v;
    for (int k = 0; k < 3; ++k) {
      char* end = nullptr;
      v[static_cast<size_t>(k)] = std::strtod(token[static_cast<size_t>(k)].c_str(), &end);
      if (end == token[static_cast<size_t>(k)].c_str() || *end != '\0')
        Fail(path, "line " + std::to_string(n) + ": '" + token[static_cast<size_t>(k)] +
                       "' is not a number");
    }
    Keep(v[0], v[1], v[2], &cloud);
  }
  return cloud;
}

// The PLY header checked before CGAL's reader sees it (it takes a property before any element
// for the last element's — undefined behaviour, found by fuzz/fuzz_cloud.cc): "ply", a format
// line, elements with counts the file's size can hold, properties of known types after their
// element, one vertex element ("vertex" or "vertices") with x, y and z each one float or
// double, and end_header within 10,000 lines.
void CheckPlyHeader(const std::string& path, std::istream& in) {
  static const std::set<std::string> kTypes = {
      "char",  "uchar", "short", "ushort",  "int",     "uint",   "float",  "double", "int8",
      "uint8", "int16", "uint16", "int32", "uint32", "float32", "float64"};
  std::error_code ec;
  const auto bytes = std::filesystem::file_size(path, ec);
  std::string line;
  if (!std::getline(in, line) || line.rfind("ply", 0) != 0) Fail(path, "not a PLY file");
  bool format = false, in_element = false, vertex = false, seen_vertex = false;
  std::set<std::string> vertex_properties;
  for (int n = 1;; ++n) {
    if (n > 10000 || !std::getline(in, line)) Fail(path, "the PLY header has no end_header");
    std::istringstream words(line);
    std::string word;
    words >> word;
    if (word == "end_header") break;
    if (word.empty() || word == "comment" || word == "obj_info") continue;
    const std::string where = "the PLY header's line " + std::to_string(n + 1) + " (" +
                              line.substr(0, 60) + ")";
    if (word == "format") {
      std::string kind, version;
      words >> kind >> version;
      if (kind != "ascii" && kind != "binary_little_endian" && kind != "binary_big_endian")
        Fail(path, where + ": format must be ascii or binary_little/big_endian");
      format = true;
    } else if (word == "element") {
      std::string name, count;
      words >> name >> count;
      if (name.empty() || count.empty() ||
          count.find_first_not_of("0123456789") != std::string::npos || count.size() > 10 ||
          std::stoull(count) > bytes)
        Fail(path, where + ": an element needs a name and a count the file's size can hold");
      in_element = true;
      // CGAL's reader takes the points of an element named either way.
      vertex = name == "vertex" || name == "vertices";
      if (vertex && seen_vertex) Fail(path, where + ": a second vertex element");
      seen_vertex = seen_vertex || vertex;
    } else if (word == "property") {
      if (!in_element) Fail(path, where + ": a property before any element");
      std::string type, name;
      words >> type;
      if (type == "list") {
        std::string count_type, item_type;
        words >> count_type >> item_type >> name;
        if (!kTypes.count(count_type) || !kTypes.count(item_type))
          Fail(path, where + ": a list of unknown types");
        // CGAL's reader takes the first property of a coordinate's name, a list for a number
        // (undefined behaviour).
        if (vertex && (name == "x" || name == "y" || name == "z"))
          Fail(path, where + ": the vertex coordinate " + name + " must be one float or double");
      } else {
        words >> name;
        if (!kTypes.count(type)) Fail(path, where + ": unknown property type '" + type + "'");
        if (vertex && (name == "x" || name == "y" || name == "z")) {
          // CGAL's reader takes a coordinate of an integer type for a float (undefined
          // behaviour, found by fuzz_cloud); scans write float or double ones.
          if (type != "float" && type != "float32" && type != "double" && type != "float64")
            Fail(path, where + ": the vertex coordinate " + name + " must be float or double");
          if (!vertex_properties.insert(name).second)
            Fail(path, where + ": the vertex coordinate " + name + " is given twice");
        }
      }
      if (name.empty()) Fail(path, where + ": a property without a name");
    } else {
      Fail(path, where + ": unknown keyword '" + word.substr(0, 20) + "'");
    }
  }
  if (!format) Fail(path, "the PLY header has no format line");
  for (const char* c : {"x", "y", "z"})
    if (!vertex_properties.count(c))
      Fail(path, std::string("the PLY's vertex element has no property ") + c);
}

PointCloud ReadPly(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) Fail(path, "cannot be opened");
  CheckPlyHeader(path, in);
  in.clear();
  in.seekg(0);
  std::vector<Point> points;
  if (!CGAL::IO::read_PLY(in, std::back_inserter(points)))
    Fail(path, "the PLY's vertices cannot be read (no x, y, z properties, or truncated)");
  PointCloud cloud;
  for (const Point& p : points) Keep(p.x(), p.y(), p.z(), &cloud);
  return cloud;
}

}  // namespace

bool IsPointCloudFile(const std::string& path) {
  const std::string e = Extension(path);
  if (e == "pcd" || e == "xyz") return true;
  if (e != "ply") return false;
  std::ifstream in(path, std::ios::binary);
  return in && PlyFaces(in) == 0;
}

PointCloud ReadPointCloud(const std::string& path, const std::string& format) {
  const std::string e = format.empty() ? Extension(path) : format;
  PointCloud cloud = e == "pcd" ? ReadPcd(path) : e == "xyz" ? ReadXyz(path) : ReadPly(path);
  if (cloud.points.empty()) {
    Fail(path, "the point cloud has no valid point (" + std::to_string(cloud.invalid_points) +
                   " rows with NaN or infinite coordinates)");
  }
  return cloud;
}

Reconstruction ReconstructSurfaceOrThrow(const std::vector<Vec3>& input,
                                         const ReconstructionOptions& options);

Reconstruction ReconstructSurface(const std::vector<Vec3>& input,
                                  const ReconstructionOptions& options) {
  constexpr size_t kMaxInput = 20'000'000;
  if (input.size() > kMaxInput) {
    throw MeshLoadError("a point cloud of " + std::to_string(input.size()) +
                        " points is beyond the " + std::to_string(kMaxInput) +
                        " this reads: thin it first");
  }
  try {
    return ReconstructSurfaceOrThrow(input, options);
  } catch (const MeshLoadError&) {
    throw;
  } catch (const std::invalid_argument&) {
    throw;
  } catch (const std::exception& e) {
    throw MeshLoadError(std::string("the surface reconstruction failed: ") + e.what());
  }
}

Reconstruction ReconstructSurfaceOrThrow(const std::vector<Vec3>& input,
                                         const ReconstructionOptions& options) {
  constexpr int kMinPoints = 16;
  if (static_cast<int>(input.size()) < kMinPoints) {
    throw MeshLoadError("a point cloud of " + std::to_string(input.size()) +
                        " points is too small to reconstruct a surface (at least " +
                        std::to_string(kMinPoints) + ")");
  }
  if (!(options.neighbours >= 6) || !(options.max_points >= kMinPoints))
    throw std::invalid_argument("reconstruction options: neighbours >= 6, max_points >= 16");
  std::vector<Point> points;
  points.reserve(input.size());
  for (const Vec3& p : input) {
    if (!IsFinite(p)) throw MeshLoadError("a point cloud point is not finite: " + ToString(p));
    points.emplace_back(p.x(), p.y(), p.z());
  }
  Reconstruction out;
  out.average_spacing_m = CGAL::compute_average_spacing<CGAL::Sequential_tag>(points, 6);
  // Thinning: a voxel grid whose cell makes the surface's points about max_points (the count
  // on a surface grows with the square of 1 / cell).
  Box box;
  for (const Vec3& p : input) box.Extend(p);
  double cell =
      out.average_spacing_m * std::sqrt(static_cast<double>(points.size()) / options.max_points);
  if (!(cell > 0.0)) cell = box.Diagonal() / std::sqrt(static_cast<double>(options.max_points));
  for (; static_cast<int>(points.size()) > options.max_points && cell > 0.0; cell *= 1.2) {
    points.erase(CGAL::grid_simplify_point_set(points, cell), points.end());
  }
  out.points_used = static_cast<int>(points.size());

  // Normals: jet fitting over k neighbours, oriented consistently along a minimum spanning
  // tree (points the orientation could not reach are dropped).
  std::vector<PointWithNormal> with_normals;
  with_normals.reserve(points.size());
  for (const Point& p : points) with_normals.emplace_back(p, Vector(0, 0, 0));
  const auto point_map = CGAL::First_of_pair_property_map<PointWithNormal>();
  const auto normal_map = CGAL::Second_of_pair_property_map<PointWithNormal>();
  CGAL::jet_estimate_normals<CGAL::Sequential_tag>(
      with_normals, options.neighbours,
      CGAL::parameters::point_map(point_map).normal_map(normal_map));
  with_normals.erase(
      CGAL::mst_orient_normals(with_normals, options.neighbours,
                               CGAL::parameters::point_map(point_map).normal_map(normal_map)),
      with_normals.end());
  if (static_cast<int>(with_normals.size()) < kMinPoints)
    throw MeshLoadError("the point cloud's normals could not be oriented (too few neighbours)");

  std::vector<Point> oriented;
  oriented.reserve(with_normals.size());
  for (const PointWithNormal& p : with_normals) oriented.push_back(p.first);
  std::vector<std::array<std::size_t, 3>> facets;
  CGAL::advancing_front_surface_reconstruction(oriented.begin(), oriented.end(),
                                               std::back_inserter(facets));
  if (facets.empty()) throw MeshLoadError("no surface could be reconstructed from the points");


  std::vector<Vec3> vertices;
  vertices.reserve(oriented.size());
  for (const Point& p : oriented) vertices.emplace_back(p.x(), p.y(), p.z());
  // The advancing front winds its faces consistently; the oriented normals decide which way
  // round (area-weighted vote of every face against its vertices' normals).
  std::vector<Face> faces;
  faces.reserve(facets.size());
  double agree = 0.0, disagree = 0.0;
  for (const auto& f : facets) {
    faces.push_back({static_cast<int>(f[0]), static_cast<int>(f[1]), static_cast<int>(f[2])});
    const Vec3 n = (vertices[f[1]] - vertices[f[0]]).cross(vertices[f[2]] - vertices[f[0]]);
    Vec3 along = Vec3::Zero();
    for (const std::size_t v : f) {
      const Vector& m = with_normals[v].second;
      along += Vec3(m.x(), m.y(), m.z());
    }
    (n.dot(along) < 0.0 ? disagree : agree) += n.norm();
  }
  if (disagree > agree) {
    for (Face& face : faces) std::swap(face[1], face[2]);
    out.faces_flipped = static_cast<int>(faces.size());
  }
  // The advancing front's output order and winding follow its triangulation's memory layout
  // (the same points give the same faces in another order, wound the other way round, after
  // other work in the process): each face turned to start at its smallest vertex (its winding
  // kept), the faces sorted, so that the same cloud is the same mesh — a world's hash is how a
  // resumed mission finds its world again.
  for (Face& f : faces) std::rotate(f.begin(), std::min_element(f.begin(), f.end()), f.end());
  std::sort(faces.begin(), faces.end());
  out.mesh = TriangleMesh(std::move(vertices), std::move(faces));
  return out;
}

}  // namespace insp::geometry
