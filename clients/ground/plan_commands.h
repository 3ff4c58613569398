// `insp plan` and `insp export`: global inspection planning and mission export.
#pragma once

#include <CLI/CLI.hpp>

namespace insp::ground {

void AddPlanCommands(CLI::App& app);

}  // namespace insp::ground
