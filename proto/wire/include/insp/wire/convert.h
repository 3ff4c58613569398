// The protocol's messages (proto/insp/v1) ⇄ the domain types, in one place for the server and
// its clients: a field means the same on both sides of the socket. FromProto validates what it
// reads and throws std::invalid_argument naming the field (the server answers
// INVALID_ARGUMENT with that message).
#pragma once

#include <string>

#include "insp/geometry/camera.h"
#include "insp/geometry/ellipsoid.h"
#include "insp/mission/events.h"
#include "insp/mission/flight.h"
#include "insp/v1/common.pb.h"
#include "insp/v1/mission.pb.h"

namespace insp::wire {

/// `what` names the field in errors ("obstacle 2 centre").
geometry::Vec3 FromProto(const v1::Vec3& v, const std::string& what);
void ToProto(const geometry::Vec3& v, v1::Vec3* out);

/// Its rotation matrix when given (exact), else from roll/pitch/yaw; validated.
geometry::Ellipsoid FromProto(const v1::Ellipsoid& e, const std::string& what);
/// Both forms: the matrix (exact) and roll/pitch/yaw (for readers that want angles).
void ToProto(const geometry::Ellipsoid& e, v1::Ellipsoid* out);

geometry::CameraPose FromProto(const v1::CameraPose& p, const std::string& what);
void ToProto(const geometry::CameraPose& p, v1::CameraPose* out);

/// An event with its pose (photos); the type by name (ToString of mission::Event::Type).
void ToProto(const mission::Event& e, v1::Event* out);
/// Throws std::invalid_argument for a type that is not an executive event.
mission::Event FromProto(const v1::Event& e);

/// The photo camera of a mission (the frustum model); FromProto validates it.
void ToProto(const geometry::CoverageOptions& c, v1::PhotoCamera* out);
geometry::CoverageOptions FromProto(const v1::PhotoCamera& c);

/// One control period of a drone (the Step protocol, flight.h).
void ToProto(const mission::DroneReport& r, v1::StepRequest* out);
/// Validated: finite time and state, finite photo triangles ids >= 0, valid obstacles.
mission::DroneReport FromProto(const v1::StepRequest& r);
void ToProto(const mission::DroneCommand& c, v1::StepReply* out);
mission::DroneCommand FromProto(const v1::StepReply& r);

}  // namespace insp::wire
