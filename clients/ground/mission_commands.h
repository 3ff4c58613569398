// `insp mission run` (a simulated mission in process) and `insp experiment thesis` (the
// thesis' experiments and the aircraft ones, with a Markdown table).
#pragma once

#include <CLI/CLI.hpp>

namespace insp::ground {

void AddMissionCommands(CLI::App& app);

}  // namespace insp::ground
