// insp: the ground-station command line.
#include <CLI/CLI.hpp>
#include <exception>
#include <iostream>

#include "mission_commands.h"
#include "plan_commands.h"
#include "world_commands.h"

int main(int argc, char** argv) {
  CLI::App app{"insp: plan, run and inspect drone inspections of a structure given as a mesh"};
  app.require_subcommand(1);
  insp::ground::AddWorldCommands(app);
  insp::ground::AddPlanCommands(app);
  insp::ground::AddMissionCommands(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const std::exception& e) {
    std::cerr << "insp: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
