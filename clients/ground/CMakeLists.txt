find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

add_executable(insp insp_main.cc plan_commands.cc world_commands.cc)
target_link_libraries(insp PRIVATE insp::geometry insp::planner CLI11::CLI11 nlohmann_json::nlohmann_json)
insp_project_target(insp)
