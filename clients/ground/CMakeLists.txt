find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

add_executable(insp insp_main.cc world_commands.cc)
target_link_libraries(insp PRIVATE insp::geometry CLI11::CLI11 nlohmann_json::nlohmann_json)
insp_project_target(insp)
