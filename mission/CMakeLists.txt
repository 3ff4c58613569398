find_package(nlohmann_json 3 REQUIRED)

# What simulator clients link (SPEC §3: never the solvers): events, reports, the simulator and
# the drone side of the Step protocol.
add_library(insp_mission_core STATIC src/events.cc src/fleet_report.cc src/flight.cc src/report.cc src/simulator.cc)
add_library(insp::mission_core ALIAS insp_mission_core)
target_include_directories(insp_mission_core PUBLIC include)
target_link_libraries(insp_mission_core PUBLIC insp::geometry insp::mpc_model Eigen3::Eigen
                                        PRIVATE nlohmann_json::nlohmann_json)
insp_project_target(insp_mission_core)

# The durable mission log (SQLite): the server writes it, `insp` reads it.
find_package(SQLite3 REQUIRED)
add_library(insp_mission_log STATIC src/log.cc)
add_library(insp::mission_log ALIAS insp_mission_log)
target_include_directories(insp_mission_log PUBLIC include)
target_link_libraries(insp_mission_log PUBLIC insp::mission_core PRIVATE SQLite::SQLite3
                                       nlohmann_json::nlohmann_json)
insp_project_target(insp_mission_log)

# The executive of Algorithm 1 and the in-process runner (MPC, planner).
add_library(insp_mission STATIC src/executive.cc src/fleet_run.cc src/fleet_traffic.cc
                          src/run.cc)
add_library(insp::mission ALIAS insp_mission)
target_include_directories(insp_mission PUBLIC include PRIVATE src)
target_link_libraries(insp_mission PUBLIC insp::mission_core insp::planner insp::mpc insp::perception
                                   PRIVATE nlohmann_json::nlohmann_json Threads::Threads)
insp_project_target(insp_mission)

if(INSP_BUILD_TESTS)
  insp_add_test(NAME mission_simulator_test SOURCES test/simulator_test.cc
                LIBS insp::mission_core)
  insp_add_test(NAME mission_executive_test SOURCES test/executive_test.cc LIBS insp::mission)
  target_link_libraries(mission_executive_test PRIVATE nlohmann_json::nlohmann_json)
  insp_add_test(NAME mission_fleet_run_test SOURCES test/fleet_run_test.cc LIBS insp::mission)
  insp_add_test(NAME mission_fleet_traffic_test SOURCES test/fleet_traffic_test.cc
                LIBS insp::mission)
  insp_add_test(NAME mission_log_test SOURCES test/log_test.cc LIBS insp::mission_log
                insp::mission)
  target_link_libraries(mission_log_test PRIVATE SQLite::SQLite3)
endif()
