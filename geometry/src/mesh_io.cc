#include "insp/geometry/mesh_io.h"

#include <algorithm>
#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <unordered_map>

namespace insp::geometry {
namespace {

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

std::string Extension(const std::string& path) {
  return Lower(std::filesystem::path(path).extension().string());
}

// Rotation taking the file's up axis to +Z (a proper rotation: handedness is kept).
Vec3 ToZUp(const Vec3& p, UpAxis up) {
  switch (up) {
    case UpAxis::kY:
      return Vec3(p.x(), -p.z(), p.y());  // +90 deg about x: glTF/Blender Y-up to Z-up
    case UpAxis::kX:
      return Vec3(-p.z(), p.y(), p.x());  // -90 deg about y
    default:
      return p;
  }
}

// Welds vertices closer than `tolerance` by snapping to a grid and checking neighbour cells.
std::vector<int> WeldVertices(const std::vector<Vec3>& points, double tolerance,
                              std::vector<Vec3>* welded) {
  std::vector<int> remap(points.size());
  if (tolerance <= 0.0) {
    *welded = points;
    for (size_t i = 0; i < points.size(); ++i) remap[i] = static_cast<int>(i);
    return remap;
  }
  struct KeyHash {
    size_t operator()(const std::array<int64_t, 3>& k) const {
      uint64_t h = 1469598103934665603ull;
      for (int64_t v : k) h = (h ^ static_cast<uint64_t>(v)) * 1099511628211ull;
      return static_cast<size_t>(h);
    }
  };
  std::unordered_map<std::array<int64_t, 3>, std::vector<int>, KeyHash> cells;
  welded->clear();
  for (size_t i = 0; i < points.size(); ++i) {
    const Vec3& p = points[i];
    const std::array<int64_t, 3> key = {static_cast<int64_t>(std::floor(p.x() / tolerance)),
                                        static_cast<int64_t>(std::floor(p.y() / tolerance)),
                                        static_cast<int64_t>(std::floor(p.z() / tolerance))};
    int found = -1;
    for (int dx = -1; dx <= 1 && found < 0; ++dx) {
      for (int dy = -1; dy <= 1 && found < 0; ++dy) {
        for (int dz = -1; dz <= 1 && found < 0; ++dz) {
          auto it = cells.find({key[0] + dx, key[1] + dy, key[2] + dz});
          if (it == cells.end()) continue;
          for (int w : it->second) {
            if (((*welded)[static_cast<size_t>(w)] - p).norm() <= tolerance) {
              found = w;
              break;
            }
          }
        }
      }
    }
    if (found < 0) {
      found = static_cast<int>(welded->size());
      welded->push_back(p);
      cells[key].push_back(found);
    }
    remap[i] = found;
  }
  return remap;
}

void CollectNode(const aiScene& scene, const aiNode& node, const aiMatrix4x4& parent,
                 std::vector<std::pair<unsigned, aiMatrix4x4>>* instances) {
  const aiMatrix4x4 transform = parent * node.mTransformation;
  for (unsigned i = 0; i < node.mNumMeshes; ++i) instances->push_back({node.mMeshes[i], transform});
  for (unsigned i = 0; i < node.mNumChildren; ++i) {
    CollectNode(scene, *node.mChildren[i], transform, instances);
  }
}

}  // namespace

bool MeshLoadOptions::IsValid(std::string* why) const {
  if (!std::isfinite(unit_scale) || unit_scale <= 0.0) {
    *why = "unit_scale (" + std::to_string(unit_scale) + ") must be a finite number > 0";
    return false;
  }
  if (!std::isfinite(weld_tolerance) || weld_tolerance < 0.0 || weld_tolerance > 0.01) {
    *why = "weld_tolerance (" + std::to_string(weld_tolerance) + ") must be in [0, 0.01]";
    return false;
  }
  return true;
}

double ParseUnitScale(const std::string& text) {
  const std::string t = Lower(text);
  if (t == "m" || t == "metre" || t == "meter" || t == "metres" || t == "meters") return 1.0;
  if (t == "cm") return 0.01;
  if (t == "mm") return 0.001;
  if (t == "in" || t == "inch") return 0.0254;
  if (t == "ft" || t == "foot" || t == "feet") return 0.3048;
  size_t used = 0;
  double value = 0.0;
  try {
    value = std::stod(t, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != t.size() || t.empty() || !std::isfinite(value) || value <= 0.0) {
    throw std::invalid_argument("unknown unit '" + text +
                                "' (use m, cm, mm, in, ft or a positive number of metres)");
  }
  return value;
}

UpAxis ParseUpAxis(const std::string& text) {
  const std::string t = Lower(text);
  if (t == "auto") return UpAxis::kAuto;
  if (t == "x") return UpAxis::kX;
  if (t == "y") return UpAxis::kY;
  if (t == "z") return UpAxis::kZ;
  throw std::invalid_argument("unknown up axis '" + text + "' (use auto, x, y or z)");
}

MeshReadResult ReadMeshFile(const std::string& path, const MeshLoadOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("mesh load options: " + why);
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw MeshLoadError(path + ": no such file");
  }
  if (std::filesystem::file_size(path, ec) == 0) throw MeshLoadError(path + ": the file is empty");

  Assimp::Importer importer;
  // Points and lines carry no surface; drop them during import.
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE, aiPrimitiveType_POINT | aiPrimitiveType_LINE);
  const unsigned flags = aiProcess_Triangulate | aiProcess_SortByPType;
  const aiScene* scene = importer.ReadFile(path, flags);
  if (scene == nullptr) {
    const std::string error = importer.GetErrorString();
    if (!importer.IsExtensionSupported(Extension(path))) {
      throw MeshLoadError(path + ": unknown mesh format '" + Extension(path) + "' (" + error + ")");
    }
    throw MeshLoadError(path + ": cannot be read: " + error);
  }
  if (scene->mRootNode == nullptr || scene->mNumMeshes == 0) {
    throw MeshLoadError(path + ": the file contains no mesh");
  }

  UpAxis up = options.up_axis;
  if (up == UpAxis::kAuto) {
    const std::string ext = Extension(path);
    up = (ext == ".gltf" || ext == ".glb") ? UpAxis::kY : UpAxis::kZ;
  }

  std::vector<std::pair<unsigned, aiMatrix4x4>> instances;
  CollectNode(*scene, *scene->mRootNode, aiMatrix4x4(), &instances);

  MeshReadResult result;
  std::vector<Vec3> points;
  std::vector<Face> faces;
  for (const auto& [mesh_index, transform] : instances) {
    if (mesh_index >= scene->mNumMeshes) continue;
    const aiMesh& mesh = *scene->mMeshes[mesh_index];
    ++result.stats.sub_meshes;
    const int base = static_cast<int>(points.size());
    // A mirroring instance transform flips the winding; undo that so normals stay outward.
    const bool mirrored = transform.Determinant() < 0.0f;
    for (unsigned v = 0; v < mesh.mNumVertices; ++v) {
      const aiVector3D p = transform * mesh.mVertices[v];
      const Vec3 q(p.x, p.y, p.z);
      if (!IsFinite(q)) {
        throw MeshLoadError(path + ": vertex " + std::to_string(v) + " of sub-mesh " +
                            std::to_string(mesh_index) + " has a non-finite coordinate " +
                            ToString(q));
      }
      points.push_back(ToZUp(q, up) * options.unit_scale);
    }
    result.stats.input_vertices += static_cast<int>(mesh.mNumVertices);
    for (unsigned f = 0; f < mesh.mNumFaces; ++f) {
      const aiFace& face = mesh.mFaces[f];
      if (face.mNumIndices != 3) {
        ++result.stats.skipped_primitives;
        continue;
      }
      Face tri;
      bool ok = true;
      for (int k = 0; k < 3; ++k) {
        const unsigned idx = face.mIndices[k];
        ok = ok && idx < mesh.mNumVertices;
        tri[static_cast<size_t>(k)] = base + static_cast<int>(idx);
      }
      if (!ok) throw MeshLoadError(path + ": face " + std::to_string(f) + " has a bad index");
      if (mirrored) std::swap(tri[1], tri[2]);
      faces.push_back(tri);
    }
  }
  if (faces.empty()) throw MeshLoadError(path + ": the file contains no triangles (no faces)");
  result.stats.input_faces = static_cast<int>(faces.size());

  Box box;
  for (const Face& f : faces) {
    for (int v : f) box.Extend(points[static_cast<size_t>(v)]);
  }
  std::vector<Vec3> welded;
  const std::vector<int> remap = WeldVertices(points, options.weld_tolerance * box.Diagonal(), &welded);
  result.stats.welded_vertices = static_cast<int>(points.size() - welded.size());
  for (Face& f : faces) {
    for (int& v : f) v = remap[static_cast<size_t>(v)];
  }
  // Drop vertices no face uses, keeping the order.
  std::vector<int> used(welded.size(), -1);
  std::vector<Vec3> compact;
  for (Face& f : faces) {
    for (int& v : f) {
      if (used[static_cast<size_t>(v)] < 0) {
        used[static_cast<size_t>(v)] = static_cast<int>(compact.size());
        compact.push_back(welded[static_cast<size_t>(v)]);
      }
      v = used[static_cast<size_t>(v)];
    }
  }
  result.soup = TriangleMesh(std::move(compact), std::move(faces));
  return result;
}

namespace {

void WriteStl(const TriangleMesh& mesh, std::ofstream& out) {
  char header[80] = "insp binary STL";
  out.write(header, sizeof(header));
  const uint32_t n = static_cast<uint32_t>(mesh.num_triangles());
  out.write(reinterpret_cast<const char*>(&n), sizeof(n));
  for (const Triangle& t : mesh.triangles()) {
    float values[12];
    const Vec3* vs[4] = {&t.normal, &t.a, &t.b, &t.c};
    for (int i = 0; i < 4; ++i) {
      for (int k = 0; k < 3; ++k) values[i * 3 + k] = static_cast<float>((*vs[i])[k]);
    }
    out.write(reinterpret_cast<const char*>(values), sizeof(values));
    const uint16_t attributes = 0;
    out.write(reinterpret_cast<const char*>(&attributes), sizeof(attributes));
  }
}

}  // namespace

void WriteMeshFile(const TriangleMesh& mesh, const std::string& path) {
  const std::string ext = Extension(path);
  if (ext != ".stl" && ext != ".obj" && ext != ".ply" && ext != ".off") {
    throw std::runtime_error(path + ": cannot write format '" + ext + "' (use .stl, .obj, .ply, .off)");
  }
  std::ofstream out(path, std::ios::binary);
  if (!out) throw std::runtime_error(path + ": cannot open for writing");
  out.precision(17);
  if (ext == ".stl") {
    WriteStl(mesh, out);
  } else if (ext == ".obj") {
    out << "# written by insp\n";
    for (const Vec3& v : mesh.vertices()) out << "v " << v.x() << ' ' << v.y() << ' ' << v.z() << '\n';
    for (const Face& f : mesh.faces()) out << "f " << f[0] + 1 << ' ' << f[1] + 1 << ' ' << f[2] + 1 << '\n';
  } else if (ext == ".ply") {
    out << "ply\nformat ascii 1.0\ncomment written by insp\nelement vertex " << mesh.num_vertices()
        << "\nproperty double x\nproperty double y\nproperty double z\nelement face "
        << mesh.num_triangles() << "\nproperty list uchar int vertex_indices\nend_header\n";
    for (const Vec3& v : mesh.vertices()) out << v.x() << ' ' << v.y() << ' ' << v.z() << '\n';
    for (const Face& f : mesh.faces()) out << "3 " << f[0] << ' ' << f[1] << ' ' << f[2] << '\n';
  } else {
    out << "OFF\n" << mesh.num_vertices() << ' ' << mesh.num_triangles() << " 0\n";
    for (const Vec3& v : mesh.vertices()) out << v.x() << ' ' << v.y() << ' ' << v.z() << '\n';
    for (const Face& f : mesh.faces()) out << "3 " << f[0] << ' ' << f[1] << ' ' << f[2] << '\n';
  }
  out.close();
  if (!out) throw std::runtime_error(path + ": write failed");
}

}  // namespace insp::geometry
