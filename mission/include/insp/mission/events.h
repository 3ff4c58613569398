// What a mission reports: the method, its events and the triangles declared infeasible.
// Plain data shared by the executive, the simulator clients and the reports.
#pragma once

#include <string>
#include <vector>

#include "insp/geometry/camera.h"
#include "insp/geometry/ellipsoid.h"

namespace insp::mission {

using geometry::Vec3;

/// How the drone moves to the next view (thesis §6-2).
enum class Method {
  kP2p,      // fly to the global planner's viewpoint (6-6)
  kOffline,  // optimise J statically first, then P2P to that point (Algorithm 2)
  kOnline,   // the MPC minimises J while moving (Algorithm 3)
};
const char* ToString(Method m);
/// "p2p", "offline", "online"; false for anything else.
bool ParseMethod(const std::string& text, Method* out);

struct Event {
  enum class Type {
    kPhoto,            // triangles: newly covered; pose
    kSegmentDone,      // segment: k
    kObstacleLearned,  // detail: centre and radii
    kRepairPlanned,    // triangles: what the repair views are for; detail: how many views
    kInfeasible,       // triangles; detail: the reason
    kMissionDone,      // detail: "complete" or "time budget spent"
  };
  Type type = Type::kPhoto;
  double time_s = 0.0;
  int segment = -1;
  std::vector<int> triangles;
  geometry::CameraPose pose;
  std::string detail;
  geometry::Ellipsoid obstacle;  // kObstacleLearned: the obstacle
};
const char* ToString(Event::Type t);

/// How the detail of a photo event starts when the photo was asked for and never reported
/// within the executive's photo_wait_s (it counts as one that saw nothing).
inline constexpr const char* kPhotoNotReported = "not reported within photo_wait_s";
/// A photo event of a photo the drone took (not one given up on).
bool PhotoTaken(const Event& e);
/// The type named by ToString; false for anything else.
bool ParseEventType(const std::string& text, Event::Type* out);

/// Sensed obstacles are named "sensed-<n>" (n ≥ 1; perception's obstacle map names its tracks
/// so, the executive renumbers them past a restored mission's): a learned obstacle with the name
/// of an earlier sensed one is its refit and replaces it.
inline constexpr const char* kSensedPrefix = "sensed-";
/// How an obstacle_learned event's detail starts when it is a sensed obstacle's refit (not a
/// new obstacle).
inline constexpr const char* kRefitted = "refitted: ";
/// n of a sensed obstacle's name; false for any other name.
bool ParseSensedName(const std::string& name, int* n);

struct InfeasibleTriangle {
  int triangle = -1;
  std::string reason;
};

/// What a mission has done so far, as its log records it: an executive restored from it
/// (Executive::Restore) goes on from there.
struct Progress {
  std::vector<int> covered;  // every triangle some photo covered
  std::vector<InfeasibleTriangle> infeasible;
  std::vector<geometry::Ellipsoid> obstacles;  // learned in flight
  int segment = 0;                             // the first segment not done
  int photos = 0;
  double score = 0.0;
};

}  // namespace insp::mission
