find_package(PkgConfig REQUIRED)
pkg_check_modules(ZMQ REQUIRED IMPORTED_TARGET libzmq)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)

add_library(insp_service STATIC
  src/dispatcher.cc
  src/fleet_service.cc
  src/handlers.cc
  src/health_service.cc
  src/mission_service.cc
  src/mission_view.cc
  src/planner_service.cc
  src/sent_files.cc
  src/server.cc
  src/sessions.cc
  src/world_service.cc)
add_library(insp::service ALIAS insp_service)
target_include_directories(insp_service PUBLIC include PRIVATE src)
target_link_libraries(insp_service PUBLIC insp::mission insp::mission_log insp::proto insp::wire insp::wire_planner insp::keys
                                   PRIVATE PkgConfig::ZMQ yaml-cpp nlohmann_json::nlohmann_json
                                           Threads::Threads)
insp_project_target(insp_service)

add_executable(inspectord src/inspectord_main.cc)
target_link_libraries(inspectord PRIVATE insp::service CLI11::CLI11)
insp_project_target(inspectord)
