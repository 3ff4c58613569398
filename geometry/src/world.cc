#include "insp/geometry/world.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <set>
#include <stdexcept>

#include "insp/geometry/scenes.h"
#include "text_internal.h"

namespace insp::geometry {
namespace {

bool IsWorldFile(const std::string& path) {
  const std::string ext = internal::Extension(path);
  return ext == ".yaml" || ext == ".yml";
}

// A world-file error that names the file and the key.
[[noreturn]] void Fail(const std::string& path, const std::string& what) {
  throw std::invalid_argument(path + ": " + what);
}

YAML::Node ReadWorldYaml(const std::string& path) {
  try {
    return YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    Fail(path, "cannot read the world file");
  } catch (const YAML::Exception& e) {
    Fail(path, std::string("not valid YAML: ") + e.what());
  }
}

void CheckKeys(const std::string& path, const YAML::Node& node, const std::string& where,
               const std::set<std::string>& allowed) {
  if (!node.IsMap()) Fail(path, where + " must be a mapping");
  for (const auto& item : node) {
    const std::string key = item.first.as<std::string>();
    if (!allowed.count(key)) {
      std::string list;
      for (const std::string& a : allowed) list += (list.empty() ? "" : ", ") + a;
      Fail(path, "unknown key '" + key + "' in " + where + " (known: " + list + ")");
    }
  }
}

Vec3 ReadVec3(const std::string& path, const YAML::Node& node, const std::string& key) {
  if (!node.IsSequence() || node.size() != 3) Fail(path, key + " must be a list of three numbers");
  Vec3 v;
  for (int i = 0; i < 3; ++i) {
    try {
      v[i] = node[static_cast<size_t>(i)].as<double>();
    } catch (const YAML::Exception&) {
      Fail(path, key + "[" + std::to_string(i) + "] is not a number");
    }
  }
  if (!IsFinite(v)) Fail(path, key + " " + ToString(v) + " is not finite");
  return v;
}

double ReadDouble(const std::string& path, const YAML::Node& node, const std::string& key) {
  double v = 0.0;
  try {
    v = node.as<double>();
  } catch (const YAML::Exception&) {
    Fail(path, key + " is not a number");
  }
  if (!std::isfinite(v)) Fail(path, key + " is not finite");
  return v;
}

template <typename T>
T ReadScalar(const std::string& path, const YAML::Node& node, const std::string& key) {
  try {
    return node.as<T>();
  } catch (const YAML::Exception&) {
    Fail(path, key + " has the wrong type");
  }
}

// The mesh a world file names, relative to the world file's folder.
std::string MeshPathOf(const std::string& path, const YAML::Node& root) {
  std::filesystem::path mesh = ReadScalar<std::string>(path, root["mesh"], "mesh");
  if (mesh.is_relative()) mesh = std::filesystem::path(path).parent_path() / mesh;
  return mesh.string();
}

}  // namespace

bool WorldOptions::IsValid(std::string* why) const {
  if (!load.IsValid(why) || !repair.IsValid(why)) return false;
  if (!std::isfinite(workspace_margin) || workspace_margin < 0.0) {
    *why = "workspace_margin (" + std::to_string(workspace_margin) + ") must be finite and >= 0";
    return false;
  }
  return true;
}

World MakeWorld(std::string name, TriangleMesh mesh, MeshReport report,
                std::vector<Ellipsoid> obstacles, double ground_z, Box workspace,
                double workspace_margin) {
  for (size_t i = 0; i < obstacles.size(); ++i) {
    if (obstacles[i].name.empty()) obstacles[i].name = "obstacle " + std::to_string(i);
    obstacles[i].Validate();
  }
  World world;
  world.name = std::move(name);
  auto shared = std::make_shared<const TriangleMesh>(std::move(mesh));
  world.index = std::make_shared<const MeshIndex>(shared);
  world.mesh = std::move(shared);
  world.mesh_report = std::move(report);
  world.ground_z = ground_z;
  if (workspace.IsEmpty()) {
    workspace = world.mesh->bounding_box().Grown(workspace_margin);
    workspace.min.z() = std::max(workspace.min.z(), ground_z);
  }
  if (workspace.IsEmpty() || !IsFinite(workspace.min) || !IsFinite(workspace.max)) {
    throw std::invalid_argument("workspace box " + ToString(workspace.min) + " .. " +
                                ToString(workspace.max) + " is empty or not finite");
  }
  world.workspace = workspace;
  world.obstacles = std::move(obstacles);
  return world;
}

World LoadWorldFile(const std::string& path, const WorldOptions& options) {
  YAML::Node root = ReadWorldYaml(path);
  CheckKeys(path, root, "the world file",
            {"mesh", "units", "up_axis", "ground_z", "workspace", "workspace_margin", "obstacles",
             "repair", "name"});
  if (!root["mesh"]) Fail(path, "missing key 'mesh' (the mesh file to inspect)");
  WorldOptions o = options;
  if (root["units"]) {
    try {
      o.load.unit_scale = ParseUnitScale(root["units"].as<std::string>());
    } catch (const std::invalid_argument& e) {
      Fail(path, std::string("units: ") + e.what());
    }
  }
  if (root["up_axis"]) {
    try {
      o.load.up_axis = ParseUpAxis(root["up_axis"].as<std::string>());
    } catch (const std::invalid_argument& e) {
      Fail(path, std::string("up_axis: ") + e.what());
    }
  }
  if (root["workspace_margin"]) {
    o.workspace_margin = ReadDouble(path, root["workspace_margin"], "workspace_margin");
  }
  if (const YAML::Node r = root["repair"]) {
    CheckKeys(path, r, "repair",
              {"fill_holes", "max_hole_edges", "stitch_borders", "max_hole_area_fraction"});
    if (r["fill_holes"])
      o.repair.fill_holes = ReadScalar<bool>(path, r["fill_holes"], "repair.fill_holes");
    if (r["stitch_borders"])
      o.repair.stitch_borders =
          ReadScalar<bool>(path, r["stitch_borders"], "repair.stitch_borders");
    if (r["max_hole_edges"])
      o.repair.max_hole_edges = ReadScalar<int>(path, r["max_hole_edges"], "repair.max_hole_edges");
    if (r["max_hole_area_fraction"]) {
      o.repair.max_hole_area_fraction =
          ReadDouble(path, r["max_hole_area_fraction"], "repair.max_hole_area_fraction");
    }
  }
  std::string why;
  if (!o.IsValid(&why)) Fail(path, why);

  RepairedMesh repaired = LoadMesh(MeshPathOf(path, root), o.load, o.repair);

  std::vector<Ellipsoid> obstacles;
  if (const YAML::Node list = root["obstacles"]) {
    if (!list.IsSequence()) Fail(path, "obstacles must be a list");
    for (size_t i = 0; i < list.size(); ++i) {
      const std::string where = "obstacles[" + std::to_string(i) + "]";
      const YAML::Node item = list[i];
      CheckKeys(path, item, where, {"name", "centre", "center", "radii", "rpy_deg"});
      Ellipsoid e;
      e.name = item["name"] ? ReadScalar<std::string>(path, item["name"], where + ".name")
                            : "obstacle " + std::to_string(i);
      const YAML::Node centre = item["centre"] ? item["centre"] : item["center"];
      if (!centre) Fail(path, where + ": missing centre");
      if (!item["radii"]) Fail(path, where + ": missing radii");
      e.centre = ReadVec3(path, centre, where + ".centre");
      e.radii = ReadVec3(path, item["radii"], where + ".radii");
      if (item["rpy_deg"]) {
        const Vec3 rpy = ReadVec3(path, item["rpy_deg"], where + ".rpy_deg") * (M_PI / 180.0);
        e.rotation = RotationFromRollPitchYaw(rpy.x(), rpy.y(), rpy.z());
      }
      try {
        e.Validate();
      } catch (const std::invalid_argument& err) {
        Fail(path, where + ": " + err.what());
      }
      obstacles.push_back(e);
    }
  }
  const double ground_z = root["ground_z"] ? ReadDouble(path, root["ground_z"], "ground_z")
                                           : repaired.mesh.bounding_box().min.z();
  Box workspace;
  if (const YAML::Node w = root["workspace"]) {
    CheckKeys(path, w, "workspace", {"min", "max"});
    if (!w["min"] || !w["max"]) Fail(path, "workspace needs both min and max");
    workspace.min = ReadVec3(path, w["min"], "workspace.min");
    workspace.max = ReadVec3(path, w["max"], "workspace.max");
    if ((workspace.min.array() >= workspace.max.array()).any()) {
      Fail(path, "workspace.min " + ToString(workspace.min) + " must be below workspace.max " +
                     ToString(workspace.max) + " in every coordinate");
    }
  }
  const std::string name =
      root["name"] ? ReadScalar<std::string>(path, root["name"], "name") : path;
  return MakeWorld(name, std::move(repaired.mesh), std::move(repaired.report), std::move(obstacles),
                   ground_z, workspace, o.workspace_margin);
}

std::vector<BundledFile> MeshReferencedFiles(const std::string& mesh_path,
                                             const MeshLoadOptions& options) {
  const std::string ext = internal::Extension(mesh_path);
  if (ext == ".stl" || ext == ".ply" || ext == ".off") return {};
  const std::filesystem::path folder =
      std::filesystem::weakly_canonical(std::filesystem::absolute(mesh_path)).parent_path();
  std::vector<BundledFile> files;
  for (const std::string& file : ReadMeshFile(mesh_path, options).referenced_files) {
    const std::filesystem::path name = std::filesystem::path(file).lexically_relative(folder);
    if (name.empty() || *name.begin() == "..") {
      throw MeshLoadError(mesh_path + ": refers to '" + file +
                          "', outside the mesh's folder: a mesh sent elsewhere may refer only "
                          "to files in its folder or below");
    }
    files.push_back({name.string(), file});
  }
  return files;
}

WorldFileBundle BundleWorldFile(const std::string& path) {
  YAML::Node root = ReadWorldYaml(path);
  if (!root.IsMap() || !root["mesh"]) Fail(path, "missing key 'mesh' (the mesh file to inspect)");
  const std::string mesh = MeshPathOf(path, root);
  const std::string name = std::filesystem::path(mesh).filename().string();
  WorldFileBundle bundle;
  bundle.files.push_back({name, mesh});
  for (BundledFile& f : MeshReferencedFiles(mesh)) {
    if (f.name == name) Fail(path, "the mesh refers to a file with its own name '" + name + "'");
    bundle.files.push_back(std::move(f));
  }
  root["mesh"] = name;
  YAML::Emitter out;
  out << root;
  bundle.world_yaml = out.c_str();
  return bundle;
}

World LoadWorld(const std::string& scene_or_file, const WorldOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("world options: " + why);
  if (IsBuiltinScene(scene_or_file)) return MakeBuiltinScene(scene_or_file);
  if (IsWorldFile(scene_or_file)) return LoadWorldFile(scene_or_file, options);
  std::error_code ec;
  const bool looks_like_path = scene_or_file.find('/') != std::string::npos ||
                               std::filesystem::path(scene_or_file).has_extension();
  if (looks_like_path && !std::filesystem::exists(scene_or_file, ec)) {
    throw MeshLoadError(scene_or_file + ": no such file");
  }
  if (!std::filesystem::exists(scene_or_file, ec)) {
    std::string names;
    for (const std::string& n : BuiltinSceneNames()) names += (names.empty() ? "" : ", ") + n;
    throw MeshLoadError("'" + scene_or_file + "' is neither a built-in scene (" + names +
                        ") nor an existing file");
  }
  RepairedMesh repaired = LoadMesh(scene_or_file, options.load, options.repair);
  const double ground_z = repaired.mesh.bounding_box().min.z();
  return MakeWorld(scene_or_file, std::move(repaired.mesh), std::move(repaired.report), {},
                   ground_z, Box{}, options.workspace_margin);
}

}  // namespace insp::geometry
