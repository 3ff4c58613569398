// The protocol's messages (proto/insp/v1) ⇄ the domain types, in one place for the server and
// its clients: a field means the same on both sides of the socket. FromProto validates what it
// reads and throws std::invalid_argument naming the field (the server answers
// INVALID_ARGUMENT with that message).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "insp/geometry/camera.h"
#include "insp/geometry/ellipsoid.h"
#include "insp/mission/events.h"
#include "insp/mission/flight.h"
#include "insp/v1/common.pb.h"
#include "insp/v1/mission.pb.h"

namespace insp::wire {

// `text` with every byte that does not start a well-formed UTF-8 sequence (no overlongs, no
// surrogates, at most U+10FFFF) replaced by '?': proto3 string fields must be UTF-8, and a
// client cannot parse a reply whose message echoes a user's raw bytes otherwise.
inline std::string ValidUtf8(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  const auto* b = reinterpret_cast<const unsigned char*>(text.data());
  const size_t n = text.size();
  for (size_t i = 0; i < n;) {
    const unsigned char c = b[i];
    size_t len = c < 0x80           ? 1
                 : (c >> 5) == 0x6  ? 2
                 : (c >> 4) == 0xe  ? 3
                 : (c >> 3) == 0x1e ? 4
                                    : 0;
    bool ok = len > 0 && i + len <= n;
    for (size_t k = 1; ok && k < len; ++k) ok = (b[i + k] & 0xc0) == 0x80;
    if (ok && len > 1) {
      uint32_t cp = c & (0xff >> (len + 1));
      for (size_t k = 1; k < len; ++k) cp = (cp << 6) | (b[i + k] & 0x3f);
      const uint32_t min[] = {0, 0, 0x80, 0x800, 0x10000};
      ok = cp >= min[len] && cp <= 0x10ffff && !(cp >= 0xd800 && cp <= 0xdfff);
    }
    if (ok) {
      out.append(text, i, len);
      i += len;
    } else {
      out += '?';
      ++i;
    }
  }
  return out;
}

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

/// A range scan: the points as packed little-endian float32 (12 bytes a point). FromProto
/// refuses a byte count that is not a whole number of points, more than kMaxScanPoints points
/// and non-finite values, naming the point.
inline constexpr size_t kMaxScanPoints = 262144;
inline constexpr int kMaxScansPerStep = 16;
void ToProto(const geometry::RangeScan& scan, v1::RangeScan* out);
geometry::RangeScan FromProto(const v1::RangeScan& scan, const std::string& what);

/// One control period of a drone (the Step protocol, flight.h).
void ToProto(const mission::DroneReport& r, v1::StepRequest* out);
/// Validated: finite time and state, finite photo triangles ids >= 0, valid obstacles, at most
/// kMaxScansPerStep valid scans.
mission::DroneReport FromProto(const v1::StepRequest& r);
void ToProto(const mission::DroneCommand& c, v1::StepReply* out);
mission::DroneCommand FromProto(const v1::StepReply& r);

}  // namespace insp::wire
