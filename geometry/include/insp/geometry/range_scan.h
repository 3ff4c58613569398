// One range scan as a drone's sensor delivers it: the sensor origin and the returns, both in
// the world frame (ENU, metres). This is what perception consumes and what travels to the
// server; it carries no truth.
#pragma once

#include <cstdint>
#include <vector>

#include "insp/geometry/types.h"

namespace insp::geometry {

struct RangeScan {
  int64_t index = 0;           // scan counter of the sensor (the seed of its noise)
  double time_s = 0.0;         // when it was taken (simulated time)
  Vec3 origin = Vec3::Zero();  // the sensor's optical centre, world frame
  std::vector<Vec3> points;    // returns, world frame; beams without a return are absent
};

}  // namespace insp::geometry
