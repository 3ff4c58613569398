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

std::string RelativeToWorldFile(const std::string& path, const std::string& file);

// The mesh a world file names, relative to the world file's folder.
std::string MeshPathOf(const std::string& path, const YAML::Node& root) {
  return RelativeToWorldFile(path, ReadScalar<std::string>(path, root["mesh"], "mesh"));
}

// A path a world file names, relative to the world file's folder.
std::string RelativeToWorldFile(const std::string& path, const std::string& file) {
  std::filesystem::path p = file;
  if (p.is_relative()) p = std::filesystem::path(path).parent_path() / p;
  return p.string();
}

// The shape keys of an obstacle entry (a part has no radii and no parts).
const char* const kShapeKeys[] = {"radii", "box", "cylinder", "parts", "mesh"};

// Which one of the shape keys the entry has; an error for none or several.
std::string ShapeKind(const std::string& path, const YAML::Node& item, const std::string& where,
                      bool allow_parts) {
  std::string kind;
  for (const char* key : kShapeKeys) {
    if (!item[key]) continue;
    if (!allow_parts && (std::string(key) == "radii" || std::string(key) == "parts"))
      Fail(path,
           where + ": a part cannot have '" + key + "' (a part is a box, a cylinder or a mesh)");
    if (!kind.empty())
      Fail(path, where + ": has both '" + kind + "' and '" + key + "' (one shape)");
    kind = key;
  }
  if (kind.empty()) {
    Fail(path,
         where + (allow_parts ? ": needs one of radii (an ellipsoid), box, cylinder, parts or mesh"
                              : ": needs one of box, cylinder or mesh"));
  }
  return kind;
}

// centre (or center) and rpy_deg; the centre defaults to the origin where it is optional.
SolidPose ReadPose(const std::string& path, const YAML::Node& item, const std::string& where,
                   bool centre_required) {
  SolidPose pose;
  const YAML::Node centre = item["centre"] ? item["centre"] : item["center"];
  if (centre) {
    pose.centre = ReadVec3(path, centre, where + ".centre");
  } else if (centre_required) {
    Fail(path, where + ": missing centre");
  }
  if (item["rpy_deg"]) {
    const Vec3 rpy = ReadVec3(path, item["rpy_deg"], where + ".rpy_deg") * (M_PI / 180.0);
    pose.rotation = RotationFromRollPitchYaw(rpy.x(), rpy.y(), rpy.z());
  }
  return pose;
}

double ReadPositive(const std::string& path, const YAML::Node& node, const std::string& key) {
  if (!node) Fail(path, "missing " + key);
  const double v = ReadDouble(path, node, key);
  if (!(v > 0.0)) Fail(path, key + " (" + std::to_string(v) + ") must be > 0");
  return v;
}

// The closed mesh, in the world frame, of an obstacle entry or (`is_part`) a part of one, of kind
// `kind` (box, cylinder, mesh or parts), posed in `frame`.
TriangleMesh ReadSolidShape(const std::string& path, const YAML::Node& item,
                            const std::string& where, const std::string& kind,
                            const SolidPose& frame, const MeshLoadOptions& load,
                            const RepairOptions& repair, bool is_part) {
  std::set<std::string> keys = {"centre", "center", "rpy_deg", kind};
  if (!is_part) keys.insert("name");
  if (kind == "mesh") keys.insert({"units", "up_axis"});
  CheckKeys(path, item, where, keys);
  const SolidPose pose =
      frame.Compose(ReadPose(path, item, where, kind == "box" || kind == "cylinder"));
  if (kind == "box") {
    const YAML::Node box = item["box"];
    CheckKeys(path, box, where + ".box", {"size"});
    if (!box["size"]) Fail(path, where + ".box: missing size");
    const Vec3 size = ReadVec3(path, box["size"], where + ".box.size");
    if ((size.array() <= 0.0).any())
      Fail(path, where + ".box.size " + ToString(size) + " must be > 0 in every coordinate");
    return MakeBoxMesh(size, pose);
  }
  if (kind == "cylinder") {
    const YAML::Node c = item["cylinder"];
    CheckKeys(path, c, where + ".cylinder", {"radius", "height", "segments"});
    const double radius = ReadPositive(path, c["radius"], where + ".cylinder.radius");
    const double height = ReadPositive(path, c["height"], where + ".cylinder.height");
    int segments = 24;
    if (c["segments"]) {
      segments = ReadScalar<int>(path, c["segments"], where + ".cylinder.segments");
      if (segments < 3)
        Fail(path, where + ".cylinder.segments (" + std::to_string(segments) + ") must be >= 3");
    }
    return MakeCylinderMesh(radius, height, pose, segments);
  }
  if (kind == "parts") {
    const YAML::Node parts = item["parts"];
    if (!parts.IsSequence() || parts.size() == 0)
      Fail(path, where + ".parts must be a non-empty list");
    TriangleMesh mesh;
    for (size_t j = 0; j < parts.size(); ++j) {
      const std::string at = where + ".parts[" + std::to_string(j) + "]";
      if (!parts[j].IsMap()) Fail(path, at + " must be a mapping");
      const std::string part_kind = ShapeKind(path, parts[j], at, /*allow_parts=*/false);
      mesh = Concatenate(mesh,
                         ReadSolidShape(path, parts[j], at, part_kind, pose, load, repair, true));
    }
    return mesh;
  }
  // A mesh file: its own units (default metres) and up axis (default the world's).
  MeshLoadOptions o = load;
  o.unit_scale = 1.0;
  if (item["units"]) {
    try {
      o.unit_scale = ParseUnitScale(ReadScalar<std::string>(path, item["units"], where + ".units"));
    } catch (const std::invalid_argument& e) {
      Fail(path, where + ".units: " + e.what());
    }
  }
  if (item["up_axis"]) {
    try {
      o.up_axis = ParseUpAxis(ReadScalar<std::string>(path, item["up_axis"], where + ".up_axis"));
    } catch (const std::invalid_argument& e) {
      Fail(path, where + ".up_axis: " + e.what());
    }
  }
  const std::string file = ReadScalar<std::string>(path, item["mesh"], where + ".mesh");
  RepairedMesh repaired = LoadMesh(RelativeToWorldFile(path, file), o, repair);
  if (!repaired.report.closed) {
    Fail(path, where + ".mesh '" + file + "' is not closed after repair (" +
                   std::to_string(repaired.report.boundary_edges_left) + " boundary edges, " +
                   std::to_string(repaired.report.holes_left) +
                   " holes left): a solid obstacle needs a closed mesh");
  }
  return Transformed(repaired.mesh, pose);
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

void SetSolidObstacles(World* world, std::vector<SolidObstacle> solids) {
  TriangleMesh all;
  std::vector<int> solid_of_triangle;
  for (size_t i = 0; i < solids.size(); ++i) {
    if (solids[i].name.empty())
      throw std::invalid_argument("solid obstacle " + std::to_string(i) + " has no name");
    if (solids[i].mesh.empty())
      throw std::invalid_argument("solid obstacle '" + solids[i].name + "' has no triangles");
    all = Concatenate(all, solids[i].mesh);
    solid_of_triangle.insert(solid_of_triangle.end(),
                             static_cast<size_t>(solids[i].mesh.num_triangles()),
                             static_cast<int>(i));
  }
  std::shared_ptr<const MeshIndex> index;
  if (!solids.empty()) {
    index = std::make_shared<const MeshIndex>(std::make_shared<const TriangleMesh>(std::move(all)));
    // A solid must have an inside: the same components test the structure's index makes.
    for (int t = 0; t < index->mesh().num_triangles(); ++t) {
      if (!index->ComponentClosed(index->Component(t))) {
        throw std::invalid_argument(
            "solid obstacle '" +
            solids[static_cast<size_t>(solid_of_triangle[static_cast<size_t>(t)])].name +
            "': its mesh is not closed (triangle " + std::to_string(t) +
            " is in an open component)");
      }
    }
  }
  world->solids = std::move(solids);
  world->solids_index = std::move(index);
  world->solid_of_triangle = std::move(solid_of_triangle);
}

std::vector<Ellipsoid> ObstaclesAsEllipsoids(const World& world) {
  std::vector<Ellipsoid> all = world.obstacles;
  for (const SolidObstacle& s : world.solids) all.push_back(s.enclosing);
  return all;
}

World KnownWorld(const World& truth, bool obstacles_known) {
  World known = truth;
  known.obstacles = obstacles_known ? ObstaclesAsEllipsoids(truth) : std::vector<Ellipsoid>{};
  SetSolidObstacles(&known, {});
  return known;
}

World MakeWorld(std::string name, TriangleMesh mesh, MeshReport report,
                std::vector<Ellipsoid> obstacles, double ground_z, Box workspace,
                double workspace_margin, std::vector<SolidObstacle> solids) {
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
  SetSolidObstacles(&world, std::move(solids));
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
  std::vector<SolidObstacle> solids;
  if (const YAML::Node list = root["obstacles"]) {
    if (!list.IsSequence()) Fail(path, "obstacles must be a list");
    for (size_t i = 0; i < list.size(); ++i) {
      std::string where = "obstacles[" + std::to_string(i) + "]";
      const YAML::Node item = list[i];
      if (!item.IsMap()) Fail(path, where + " must be a mapping");
      const std::string name = item["name"]
                                   ? ReadScalar<std::string>(path, item["name"], where + ".name")
                                   : "obstacle " + std::to_string(i);
      const std::string kind = ShapeKind(path, item, where, /*allow_parts=*/true);
      if (kind != "radii") {
        // A solid's field errors name it here; an ellipsoid's Validate names it itself.
        if (item["name"]) where += " '" + name + "'";
        TriangleMesh mesh =
            ReadSolidShape(path, item, where, kind, SolidPose{}, o.load, o.repair, false);
        try {
          solids.push_back(MakeSolidObstacle(name, std::move(mesh)));
        } catch (const std::invalid_argument& err) {
          Fail(path, where + ": " + err.what());
        }
        continue;
      }
      CheckKeys(path, item, where, {"name", "centre", "center", "radii", "rpy_deg"});
      Ellipsoid e;
      e.name = name;
      e.radii = ReadVec3(path, item["radii"], where + ".radii");
      const SolidPose pose = ReadPose(path, item, where, /*centre_required=*/true);
      e.centre = pose.centre;
      e.rotation = pose.rotation;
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
  World world = MakeWorld(name, std::move(repaired.mesh), std::move(repaired.report),
                          std::move(obstacles), ground_z, workspace, o.workspace_margin,
                          std::move(solids));
  if (!repaired.cloud_points.empty())
    world.cloud = std::make_shared<const std::vector<Vec3>>(std::move(repaired.cloud_points));
  return world;
}

std::vector<BundledFile> MeshReferencedFiles(const std::string& mesh_path,
                                             const MeshLoadOptions& options) {
  const std::string ext = internal::Extension(mesh_path);
  if (ext == ".stl" || ext == ".ply" || ext == ".off" || ext == ".pcd" || ext == ".xyz") return {};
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
  // Obstacle meshes each in a folder of their own: their file names (and those of the files
  // they refer to) cannot collide with the structure's or with each other's.
  auto bundle_obstacle_mesh = [&](YAML::Node item, const std::string& folder) {
    if (!item.IsMap() || !item["mesh"]) return;
    const std::string where = folder;
    const std::string file =
        RelativeToWorldFile(path, ReadScalar<std::string>(path, item["mesh"], where + " mesh"));
    const std::string renamed = folder + "/" + std::filesystem::path(file).filename().string();
    bundle.files.push_back({renamed, file});
    for (BundledFile& f : MeshReferencedFiles(file)) {
      f.name = folder + "/" + f.name;
      if (f.name == renamed)
        Fail(path, "the obstacle mesh '" + file + "' refers to a file with its own name");
      bundle.files.push_back(std::move(f));
    }
    item["mesh"] = renamed;
  };
  if (const YAML::Node list = root["obstacles"]; list && list.IsSequence()) {
    for (size_t i = 0; i < list.size(); ++i) {
      const std::string folder = "obstacles/" + std::to_string(i);
      YAML::Node item = list[i];
      bundle_obstacle_mesh(item, folder);
      if (item.IsMap() && item["parts"] && item["parts"].IsSequence()) {
        YAML::Node parts = item["parts"];
        for (size_t j = 0; j < parts.size(); ++j)
          bundle_obstacle_mesh(parts[j], folder + "/" + std::to_string(j));
      }
    }
  }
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
  World world = MakeWorld(scene_or_file, std::move(repaired.mesh), std::move(repaired.report),
                          {}, ground_z, Box{}, options.workspace_margin);
  if (!repaired.cloud_points.empty())
    world.cloud = std::make_shared<const std::vector<Vec3>>(std::move(repaired.cloud_points));
  return world;
}

}  // namespace insp::geometry
