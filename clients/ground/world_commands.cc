#include "world_commands.h"

#include <chrono>
#include <iomanip>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "cli_util.h"
#include "insp/geometry/mesh_io.h"
#include "insp/geometry/scenes.h"
#include "insp/geometry/world.h"
#include "insp/v1/world.pb.h"
#include "rpc_client.h"
#include "world_upload.h"

namespace insp::ground {
namespace {

using geometry::Vec3;
using nlohmann::json;

json ToJson(const Vec3& v) { return json::array({v.x(), v.y(), v.z()}); }

json ReportJson(const geometry::MeshReport& r) {
  return {{"input_vertices", r.input_vertices},
          {"input_faces", r.input_faces},
          {"degenerate_faces", r.degenerate_faces},
          {"duplicate_faces", r.duplicate_faces},
          {"boundary_edges", r.boundary_edges},
          {"non_manifold_edges", r.non_manifold_edges},
          {"holes", r.holes},
          {"duplicate_vertices_merged", r.duplicate_vertices_merged},
          {"faces_removed", r.faces_removed},
          {"non_manifold_vertices_split", r.non_manifold_vertices_split},
          {"borders_stitched", r.borders_stitched},
          {"holes_filled", r.holes_filled},
          {"faces_added", r.faces_added},
          {"faces_reoriented", r.faces_reoriented},
          {"holes_left", r.holes_left},
          {"boundary_edges_left", r.boundary_edges_left},
          {"components", r.components},
          {"components_closed", r.components_closed},
          {"closed", r.closed},
          {"manifold", r.manifold},
          {"outward_oriented", r.outward_oriented},
          {"self_intersections", r.self_intersections},
          {"warnings", r.warnings}};
}

json WorldJson(const geometry::World& w, double load_seconds) {
  json obstacles = json::array();
  for (const geometry::Ellipsoid& e : w.obstacles) {
    obstacles.push_back(
        {{"name", e.name}, {"centre", ToJson(e.centre)}, {"radii", ToJson(e.radii)}});
  }
  // Solid obstacles: their mesh's size and box, and the enclosing ellipsoid a controller
  // told the obstacles would get.
  json solids = json::array();
  for (const geometry::SolidObstacle& solid : w.solids) {
    const geometry::Ellipsoid& e = solid.enclosing;
    solids.push_back({{"name", solid.name},
                      {"triangles", solid.mesh.num_triangles()},
                      {"bbox_min", ToJson(solid.mesh.bounding_box().min)},
                      {"bbox_max", ToJson(solid.mesh.bounding_box().max)},
                      {"enclosing", {{"centre", ToJson(e.centre)}, {"radii", ToJson(e.radii)}}}});
  }
  const geometry::Box& box = w.mesh->bounding_box();
  return {
      {"name", w.name},
      {"triangles", w.mesh->num_triangles()},
      {"vertices", w.mesh->num_vertices()},
      {"area_m2", w.mesh->surface_area()},
      {"volume_m3", w.mesh_report.closed ? json(geometry::SignedVolume(*w.mesh)) : json(nullptr)},
      {"closed", w.mesh_report.closed},
      {"manifold", w.mesh_report.manifold},
      {"outward_oriented", w.mesh_report.outward_oriented},
      {"bbox_min", ToJson(box.min)},
      {"bbox_max", ToJson(box.max)},
      {"workspace_min", ToJson(w.workspace.min)},
      {"workspace_max", ToJson(w.workspace.max)},
      {"ground_z", w.ground_z},
      {"obstacles", obstacles},
      {"solids", solids},
      {"report", ReportJson(w.mesh_report)},
      {"load_time_s", load_seconds}};
}

void PrintWorld(const geometry::World& w, double load_seconds) {
  const geometry::Box& box = w.mesh->bounding_box();
  const auto fmt = [](const Vec3& v) {
    std::ostringstream out;
    out << std::fixed << std::setprecision(3) << "(" << v.x() << ", " << v.y() << ", " << v.z()
        << ")";
    return out.str();
  };
  std::cout << "world " << w.name << " (loaded in " << std::fixed << std::setprecision(2)
            << load_seconds << " s)\n"
            << "  triangles: " << w.mesh->num_triangles()
            << ", vertices: " << w.mesh->num_vertices()
            << "\n  surface area: " << std::setprecision(2) << w.mesh->surface_area() << " m^2";
  if (w.mesh_report.closed) std::cout << ", volume: " << geometry::SignedVolume(*w.mesh) << " m^3";
  std::cout << "\n  bounding box: " << fmt(box.min) << " .. " << fmt(box.max) << "  size "
            << fmt(box.Size()) << "\n  workspace: " << fmt(w.workspace.min) << " .. "
            << fmt(w.workspace.max) << ", ground z = " << w.ground_z << "\n  mesh: ";
  std::string summary = w.mesh_report.Summary();
  for (size_t pos = 0; (pos = summary.find('\n', pos)) != std::string::npos; pos += 7) {
    summary.replace(pos, 1, "\n        ");
  }
  std::cout << summary << "\n  obstacles: " << w.obstacles.size() << "\n";
  for (const geometry::Ellipsoid& e : w.obstacles) {
    std::cout << "    " << std::left << std::setw(14) << e.name << std::right << " centre "
              << fmt(e.centre) << " radii " << fmt(e.radii) << "\n";
  }
  std::cout << "  solid obstacles: " << w.solids.size() << "\n";
  for (const geometry::SolidObstacle& solid : w.solids) {
    const geometry::Box& b = solid.mesh.bounding_box();
    std::cout << "    " << std::left << std::setw(14) << solid.name << std::right << " "
              << solid.mesh.num_triangles() << " triangles, box " << fmt(b.min) << " .. "
              << fmt(b.max) << "\n";
  }
}

struct WorldArgs {
  std::string scene;
  std::string units = "m";
  std::string up_axis = "auto";
  bool json = false;
  std::string out;
  std::string server = "tcp://127.0.0.1:5555";
  bool shared = false, known_obstacles = false;
  uint64_t world_id = 0;
};

// A world on the server, with the field names `insp world info --json` uses where they match.
json ServerWorldJson(const v1::WorldInfo& w) {
  const auto vec = [](const v1::Vec3& v) { return json::array({v.x(), v.y(), v.z()}); };
  return {{"world_id", w.world_id()},
          {"name", w.name()},
          {"triangles", w.triangles()},
          {"area_m2", w.surface_area_m2()},
          {"closed", w.closed()},
          {"workspace_min", vec(w.workspace_min())},
          {"workspace_max", vec(w.workspace_max())},
          {"known_obstacles", w.known_obstacles()},
          {"warnings", json(std::vector<std::string>(w.warnings().begin(), w.warnings().end()))},
          {"shared", w.shared()}};
}

void PrintServerWorld(const v1::WorldInfo& w) {
  std::cout << std::fixed << std::setprecision(2) << "world " << w.world_id() << " '" << w.name()
            << "': " << w.triangles() << " triangles, " << w.surface_area_m2() << " m^2, "
            << (w.closed() ? "closed" : "open") << ", " << w.known_obstacles() << " known obstacles"
            << (w.shared() ? ", shared" : "") << "\n";
  for (const std::string& warning : w.warnings()) std::cout << "  warning: " << warning << "\n";
}

geometry::WorldOptions Options(const WorldArgs& args) {
  geometry::WorldOptions o;
  o.load.unit_scale = geometry::ParseUnitScale(args.units);
  o.load.up_axis = geometry::ParseUpAxis(args.up_axis);
  return o;
}

void AddSceneArgs(CLI::App* cmd, WorldArgs* args) {
  std::string names;
  for (const std::string& n : geometry::BuiltinSceneNames())
    names += (names.empty() ? "" : ", ") + n;
  cmd->add_option("scene", args->scene,
                  "built-in scene (" + names +
                      "), a mesh file (STL, OBJ, PLY, OFF, glTF/GLB) or a "
                      "world file (.yaml)")
      ->required();
  cmd->add_option("--units", args->units,
                  "units of a mesh file: m, cm, mm, in, ft or metres per unit");
  cmd->add_option("--up-axis", args->up_axis, "up axis of a mesh file: auto, x, y, z");
}

}  // namespace

void AddWorldCommands(CLI::App& app) {
  CLI::App* world = app.add_subcommand("world", "inspect, validate and save scenes and meshes");
  world->require_subcommand(1);
  auto args = std::make_shared<WorldArgs>();

  CLI::App* info = world->add_subcommand("info", "load and validate a scene; print its report");
  AddSceneArgs(info, args.get());
  info->add_flag("--json", args->json, "print one JSON object");
  info->callback([args] {
    const auto start = std::chrono::steady_clock::now();
    const geometry::World w = geometry::LoadWorld(args->scene, Options(*args));
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (args->json) {
      std::cout << WorldJson(w, seconds).dump(2) << "\n";
    } else {
      PrintWorld(w, seconds);
    }
  });

  // On a server: the worlds it holds (World/Create, List, Delete).
  CLI::App* create = world->add_subcommand(
      "create", "create a world on inspectord (a mesh or world file is sent with its files)");
  AddSceneArgs(create, args.get());
  create->add_option("--server", args->server, "inspectord endpoint")->capture_default_str();
  create->add_flag("--shared", args->shared, "every client of the server may see, plan and fly it");
  create->add_flag("--known-obstacles", args->known_obstacles,
                   "the planner and the executive know its obstacles from the start");
  create->add_flag("--json", args->json, "print one JSON object");
  create->callback([args] {
    client::RpcClient rpc(args->server, 10.0, 2, CommandLineCurve());
    client::WorldSource source;
    source.scene_or_file = args->scene;
    source.units = args->units;
    source.up_axis = args->up_axis;
    source.shared = args->shared;
    source.obstacles_known = args->known_obstacles;
    const v1::WorldInfo w = client::CreateWorld(rpc, source);
    if (args->json) {
      std::cout << ServerWorldJson(w).dump(2) << "\n";
    } else {
      PrintServerWorld(w);
    }
  });
  CLI::App* list = world->add_subcommand("list", "the worlds of inspectord this client may see");
  list->add_option("--server", args->server, "inspectord endpoint")->capture_default_str();
  list->add_flag("--json", args->json, "print one JSON array");
  list->callback([args] {
    client::RpcClient rpc(args->server, 10.0, 2, CommandLineCurve());
    v1::ListWorldsReply worlds;
    rpc.Call("/insp.v1.World/List", v1::ListWorldsRequest{}, &worlds);
    json all = json::array();
    for (const v1::WorldInfo& w : worlds.worlds()) {
      if (args->json) {
        all.push_back(ServerWorldJson(w));
      } else {
        PrintServerWorld(w);
      }
    }
    if (args->json) std::cout << all.dump(2) << "\n";
  });
  CLI::App* remove =
      world->add_subcommand("delete", "delete a world of inspectord (and its plans)");
  remove->add_option("world_id", args->world_id, "the world's id (insp world list)")->required();
  remove->add_option("--server", args->server, "inspectord endpoint")->capture_default_str();
  remove->callback([args] {
    client::RpcClient rpc(args->server, 10.0, 2, CommandLineCurve());
    v1::DeleteWorldRequest request;
    request.set_world_id(args->world_id);
    v1::DeleteWorldReply reply;
    rpc.Call("/insp.v1.World/Delete", request, &reply);
    std::cout << "deleted world " << args->world_id << "\n";
  });

  CLI::App* save = world->add_subcommand("save", "write a scene's (repaired) mesh to a file");
  AddSceneArgs(save, args.get());
  save->add_option("file", args->out, "output file: .stl, .obj, .ply or .off")->required();
  save->callback([args] {
    const geometry::World w = geometry::LoadWorld(args->scene, Options(*args));
    geometry::WriteMeshFile(*w.mesh, args->out);
    std::cout << "wrote " << w.mesh->num_triangles() << " triangles to " << args->out << "\n";
  });
}

}  // namespace insp::ground
