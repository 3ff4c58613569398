// Fuzzes the plan JSON reader (`insp mission run --plan`, plans handed around as files): a
// malformed plan must give std::invalid_argument naming the problem, nothing else; a plan it
// accepts must write back to JSON that reads to the same plan.
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "insp/planner/export.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  insp::planner::Plan plan;
  try {
    plan = insp::planner::PlanFromJson(std::string(reinterpret_cast<const char*>(data), size));
  } catch (const std::invalid_argument&) {
    return 0;
  }
  const std::string again = insp::planner::PlanToJson(plan);
  if (insp::planner::PlanToJson(insp::planner::PlanFromJson(again)) != again) __builtin_trap();
  return 0;
}
