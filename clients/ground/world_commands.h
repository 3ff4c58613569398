// `insp world ...`: inspect, validate and save scenes and meshes.
#pragma once

#include <CLI/CLI.hpp>

namespace insp::ground {

/// Adds the `world` command group (info, save) to the CLI.
void AddWorldCommands(CLI::App& app);

}  // namespace insp::ground
