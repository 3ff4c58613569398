#include "insp/geometry/scenes.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <stdexcept>

#include "aircraft_mesh.h"

namespace insp::geometry {
namespace {

constexpr double kCubeSize = 5.0;         // m, Fig. 6-1
constexpr int kCubeSubdivisions = 4;      // 4×4 squares, 32 triangles per face
constexpr double kWorkspaceMargin = 6.0;  // m, d_max

Ellipsoid Obstacle(std::string name, Vec3 centre, Vec3 radii) {
  Ellipsoid e;
  e.name = std::move(name);
  e.centre = centre;
  e.radii = radii;
  return e;
}

World FromMesh(const std::string& name, const TriangleMesh& mesh, std::vector<Ellipsoid> obstacles,
               std::vector<SolidObstacle> solids = {}) {
  RepairedMesh repaired = RepairMesh(mesh);
  return MakeWorld(name, std::move(repaired.mesh), std::move(repaired.report), std::move(obstacles),
                   0.0, Box{}, kWorkspaceMargin, std::move(solids));
}

SolidPose At(const Vec3& centre, double yaw = 0.0, double pitch = 0.0) {
  return {centre, RotationFromRollPitchYaw(0.0, pitch, yaw)};
}

// A person standing on the ground at (x, y): 0.3 m radius, 1.8 m tall.
SolidObstacle Person(std::string name, double x, double y) {
  return MakeSolidObstacle(std::move(name), MakeCylinderMesh(0.3, 1.8, At(Vec3(x, y, 0.9))));
}

// The cube stands on the ground centred on the origin; the obstacles stand where the
// obstacle-free views of four faces would be (1–3 m out), occluding them and blocking
// the straight tour edges between them.
std::vector<Ellipsoid> CubeClutter() {
  return {
      Obstacle("person east", Vec3(4.0, 0.6, 0.9), Vec3(0.3, 0.3, 0.9)),
      Obstacle("pole south", Vec3(-0.8, -4.2, 2.5), Vec3(0.15, 0.15, 2.5)),
      Obstacle("ladder west", Vec3(-4.3, 1.2, 1.8), Vec3(0.4, 0.7, 1.8)),
      Obstacle("lamp above", Vec3(0.5, 0.5, 7.2), Vec3(1.2, 0.8, 0.3)),
  };
}

// The cube-clutter obstacles as boxes and cylinders of about their size, in their place: a
// vertical ellipsoid becomes a cylinder of its horizontal radius and its full height, the
// others a box of (π/6)^(1/3) ≈ 0.81 of the ellipsoid's extent per axis, which has the
// ellipsoid's volume.
std::vector<SolidObstacle> CubeClutterSolids() {
  const double k = std::cbrt(M_PI / 6.0);
  return {
      Person("person east", 4.0, 0.6),
      MakeSolidObstacle("pole south", MakeCylinderMesh(0.15, 5.0, At(Vec3(-0.8, -4.2, 2.5)))),
      MakeSolidObstacle("ladder west",
                        MakeBoxMesh(k * Vec3(0.8, 1.4, 3.6), At(Vec3(-4.3, 1.2, 1.8)))),
      MakeSolidObstacle("lamp above",
                        MakeBoxMesh(k * Vec3(2.4, 1.6, 0.6), At(Vec3(0.5, 0.5, 7.2)))),
  };
}

// Where ground equipment and people go, from the aircraft's own extent so that the layout
// follows the model: nose (the end away from the fin), wings (the widest section), tail.
struct AircraftLandmarks {
  double nose_x, tail_x, wing_x;
  double forward;  // unit step towards the nose
};

AircraftLandmarks LandmarksOf(const TriangleMesh& mesh) {
  const Box box = mesh.bounding_box();
  Vec3 top = mesh.vertices().front(), wingtip = top;
  for (const Vec3& v : mesh.vertices()) {
    if (v.z() > top.z()) top = v;
    if (v.y() > wingtip.y()) wingtip = v;
  }
  const bool nose_at_min_x = top.x() > box.Centre().x();
  return {nose_at_min_x ? box.min.x() : box.max.x(), nose_at_min_x ? box.max.x() : box.min.x(),
          wingtip.x(), nose_at_min_x ? -1.0 : 1.0};
}

// Ground equipment and people around the aircraft.
std::vector<Ellipsoid> AircraftClutter(const TriangleMesh& mesh) {
  const auto [nose_x, tail_x, wing_x, forward] = LandmarksOf(mesh);
  return {
      Obstacle("tug", Vec3(nose_x + forward * 3.5, 0.0, 0.8), Vec3(1.8, 1.0, 0.8)),
      Obstacle("stairs", Vec3(nose_x - forward * 6.0, 4.5, 1.8), Vec3(2.2, 1.0, 1.8)),
      Obstacle("fuel truck", Vec3(wing_x - forward * 1.0, -9.5, 1.5), Vec3(4.0, 1.2, 1.5)),
      Obstacle("mechanic 1", Vec3(wing_x + forward * 2.0, 5.5, 0.9), Vec3(0.3, 0.3, 0.9)),
      Obstacle("mechanic 2", Vec3(nose_x - forward * 12.0, -3.5, 0.9), Vec3(0.3, 0.3, 0.9)),
      Obstacle("inspector", Vec3(tail_x + forward * 4.0, -4.0, 0.9), Vec3(0.3, 0.3, 0.9)),
      Obstacle("light mast", Vec3(tail_x - forward * 3.0, 7.0, 6.0), Vec3(0.25, 0.25, 6.0)),
      Obstacle("work platform", Vec3(tail_x + forward * 2.5, 3.5, 4.0), Vec3(1.5, 1.0, 0.4)),
  };
}

// The aircraft-clutter layout with true shapes (the same reference points: nose, wing tip, tail):
// a stair truck (chassis and an inclined flight of stairs above it, apart), a tug, a work
// platform (a deck on four posts, apart; at 3 m, so that its enclosing ellipsoid stays below the
// tailplane) and three people. Each stands clear of the aircraft by more than the drone's
// diameter, and its enclosing ellipsoid clear of it too, so it blocks views and tour edges
// without walling a viewpoint off, whether the controller knows it exactly or as an ellipsoid.
std::vector<SolidObstacle> AircraftHangarSolids(const TriangleMesh& mesh) {
  const auto [nose_x, tail_x, wing_x, forward] = LandmarksOf(mesh);
  // The flight rises towards the nose, 30° up; pitch about y turns local +x down for a
  // positive angle, so the sign follows `forward`.
  const double stairs_x = nose_x - forward * 6.0, stairs_y = 4.5;
  const double rise = forward * 30.0 * M_PI / 180.0;
  TriangleMesh stairs = MakeBoxMesh(Vec3(4.4, 2.0, 1.2), At(Vec3(stairs_x, stairs_y, 0.6)));
  stairs = Concatenate(
      stairs, MakeBoxMesh(Vec3(3.6, 1.0, 0.3), At(Vec3(stairs_x, stairs_y, 2.3), 0.0, -rise)));
  const double deck_x = tail_x + forward * 2.5, deck_y = 3.5;
  TriangleMesh platform = MakeBoxMesh(Vec3(2.6, 1.8, 0.3), At(Vec3(deck_x, deck_y, 3.0)));
  for (const double dx : {-1.1, 1.1}) {
    for (const double dy : {-0.7, 0.7}) {
      platform = Concatenate(platform,
                             MakeCylinderMesh(0.08, 2.8, At(Vec3(deck_x + dx, deck_y + dy, 1.4))));
    }
  }
  return {
      MakeSolidObstacle("stair truck", std::move(stairs)),
      MakeSolidObstacle(
          "tug", MakeBoxMesh(Vec3(3.0, 1.8, 1.5), At(Vec3(nose_x + forward * 3.5, 0.0, 0.75)))),
      MakeSolidObstacle("work platform", std::move(platform)),
      Person("mechanic 1", wing_x + forward * 2.0, 5.5),
      Person("mechanic 2", nose_x - forward * 12.0, -3.5),
      Person("inspector", tail_x + forward * 4.0, -4.0),
  };
}

}  // namespace

TriangleMesh MakeCubeMesh(const Vec3& min_corner, double size, int n) {
  if (!(size > 0.0) || n < 1) throw std::invalid_argument("cube: size must be > 0 and n >= 1");
  std::vector<Vec3> vertices;
  std::vector<Face> faces;
  std::map<std::array<double, 3>, int> ids;
  auto vertex = [&](const Vec3& p) {
    const auto [it, inserted] =
        ids.try_emplace({p.x(), p.y(), p.z()}, static_cast<int>(vertices.size()));
    if (inserted) vertices.push_back(p);
    return it->second;
  };
  // Each face: origin corner (in units of `size`) and axes u, v with u × v outward.
  struct FaceFrame {
    Vec3 origin, u, v;
  };
  const Vec3 x = Vec3::UnitX(), y = Vec3::UnitY(), z = Vec3::UnitZ();
  const std::array<FaceFrame, 6> frames = {{{Vec3::Zero(), y, x},
                                            {z, x, y},
                                            {Vec3::Zero(), x, z},
                                            {y, z, x},
                                            {Vec3::Zero(), z, y},
                                            {x, y, z}}};
  for (const FaceFrame& f : frames) {
    auto at = [&](int i, int j) {
      // Same arithmetic for every face, so shared edge vertices coincide exactly.
      const Vec3 unit =
          f.origin + f.u * (static_cast<double>(i) / n) + f.v * (static_cast<double>(j) / n);
      return vertex(min_corner + size * unit);
    };
    for (int i = 0; i < n; ++i) {
      for (int j = 0; j < n; ++j) {
        const int p00 = at(i, j), p10 = at(i + 1, j), p11 = at(i + 1, j + 1), p01 = at(i, j + 1);
        faces.push_back({p00, p10, p11});
        faces.push_back({p00, p11, p01});
      }
    }
  }
  return TriangleMesh(std::move(vertices), std::move(faces));
}

std::vector<std::string> BuiltinSceneNames() {
  return {"cube",           "cube-clutter",     "aircraft",
          "aircraft-tail",  "aircraft-clutter", "cube-clutter-mesh",
          "aircraft-hangar"};
}

bool IsBuiltinScene(const std::string& name) {
  const auto names = BuiltinSceneNames();
  return std::find(names.begin(), names.end(), name) != names.end();
}

World MakeBuiltinScene(const std::string& name) {
  const Vec3 cube_min(-0.5 * kCubeSize, -0.5 * kCubeSize, 0.0);
  if (name == "cube")
    return FromMesh(name, MakeCubeMesh(cube_min, kCubeSize, kCubeSubdivisions), {});
  if (name == "cube-clutter") {
    return FromMesh(name, MakeCubeMesh(cube_min, kCubeSize, kCubeSubdivisions), CubeClutter());
  }
  if (name == "aircraft") return FromMesh(name, internal::BuildAircraftMesh(), {});
  if (name == "aircraft-tail") return FromMesh(name, internal::BuildAircraftTailMesh(), {});
  if (name == "aircraft-clutter") {
    TriangleMesh mesh = internal::BuildAircraftMesh();
    std::vector<Ellipsoid> clutter = AircraftClutter(mesh);
    return FromMesh(name, mesh, std::move(clutter));
  }
  if (name == "cube-clutter-mesh") {
    return FromMesh(name, MakeCubeMesh(cube_min, kCubeSize, kCubeSubdivisions), {},
                    CubeClutterSolids());
  }
  if (name == "aircraft-hangar") {
    TriangleMesh mesh = internal::BuildAircraftMesh();
    std::vector<SolidObstacle> solids = AircraftHangarSolids(mesh);
    return FromMesh(name, mesh, {}, std::move(solids));
  }
  std::string names;
  for (const std::string& n : BuiltinSceneNames()) names += (names.empty() ? "" : ", ") + n;
  throw std::invalid_argument("unknown scene '" + name + "' (built-in scenes: " + names + ")");
}

}  // namespace insp::geometry
