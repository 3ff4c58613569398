#include "insp/mission/events.h"

#include <cstring>

namespace insp::mission {

bool ParseSensedName(const std::string& name, int* n) {
  const size_t prefix = std::strlen(kSensedPrefix);
  if (name.size() <= prefix || name.size() > prefix + 9 || name.compare(0, prefix, kSensedPrefix))
    return false;
  int value = 0;
  for (size_t i = prefix; i < name.size(); ++i) {
    if (name[i] < '0' || name[i] > '9') return false;
    value = 10 * value + (name[i] - '0');
  }
  if (value < 1 || name[prefix] == '0') return false;
  *n = value;
  return true;
}

const char* ToString(Method m) {
  switch (m) {
    case Method::kP2p:
      return "p2p";
    case Method::kOffline:
      return "offline";
    case Method::kOnline:
      return "online";
  }
  return "unknown";
}

bool ParseMethod(const std::string& text, Method* out) {
  for (Method m : {Method::kP2p, Method::kOffline, Method::kOnline}) {
    if (text == ToString(m)) {
      *out = m;
      return true;
    }
  }
  return false;
}

const char* ToString(Event::Type t) {
  switch (t) {
    case Event::Type::kPhoto:
      return "photo";
    case Event::Type::kSegmentDone:
      return "segment_done";
    case Event::Type::kObstacleLearned:
      return "obstacle_learned";
    case Event::Type::kRepairPlanned:
      return "repair_planned";
    case Event::Type::kInfeasible:
      return "infeasible";
    case Event::Type::kMissionDone:
      return "mission_done";
  }
  return "unknown";
}

bool PhotoTaken(const Event& e) {
  return e.type == Event::Type::kPhoto && e.detail.rfind(kPhotoNotReported, 0) != 0;
}

bool ParseEventType(const std::string& text, Event::Type* out) {
  using T = Event::Type;
  for (T t : {T::kPhoto, T::kSegmentDone, T::kObstacleLearned, T::kRepairPlanned, T::kInfeasible,
              T::kMissionDone}) {
    if (text == ToString(t)) {
      *out = t;
      return true;
    }
  }
  return false;
}

}  // namespace insp::mission
