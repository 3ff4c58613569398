// The planner's options ⇄ insp.v1.PlannerOptions, for the server's Planner/Plan and `insp plan
// --server` (a library apart from convert.h: the simulator clients never link the planner).
#pragma once

#include "insp/planner/planner.h"
#include "insp/v1/planner.pb.h"

namespace insp::wire {

/// The defaults overridden by every field given; validated (PlannerOptions::IsValid): throws
/// std::invalid_argument naming the field ("planner options: d_min (2) must be below …").
planner::PlannerOptions FromProto(const v1::PlannerOptions& o);
/// Every field set, so that the server plans with exactly these options.
void ToProto(const planner::PlannerOptions& o, v1::PlannerOptions* out);

}  // namespace insp::wire
