find_package(PkgConfig REQUIRED)
pkg_check_modules(ZMQ REQUIRED IMPORTED_TARGET libzmq)
find_package(nlohmann_json 3 REQUIRED)

# The clients' side of the protocol: protobuf envelopes over ZeroMQ with Lazy Pirate retries.
add_library(insp_client STATIC rpc_client.cc)
add_library(insp::client ALIAS insp_client)
target_include_directories(insp_client PUBLIC .)
target_link_libraries(insp_client PUBLIC insp::proto PRIVATE insp::keys PkgConfig::ZMQ)
insp_project_target(insp_client)

# A world on inspectord from a scene name, a mesh file or a world file (sent with its files).
add_library(insp_world_upload STATIC world_upload.cc)
add_library(insp::world_upload ALIAS insp_world_upload)
target_include_directories(insp_world_upload PUBLIC .)
target_link_libraries(insp_world_upload PUBLIC insp::client PRIVATE insp::geometry)
insp_project_target(insp_world_upload)

# A simulated drone flying a mission of inspectord (insp-sim, insp … --server): the simulator
# core and the Step protocol's messages, never the solvers (SPEC §3).
add_library(insp_server_flight STATIC server_flight.cc)
add_library(insp::server_flight ALIAS insp_server_flight)
target_include_directories(insp_server_flight PUBLIC .)
target_link_libraries(insp_server_flight PUBLIC insp::client insp::world_upload insp::mission_core
                                         PRIVATE insp::wire nlohmann_json::nlohmann_json)
insp_project_target(insp_server_flight)

# A fleet of simulated drones flying one inspection of inspectord, a thread per drone.
add_library(insp_fleet_flight STATIC fleet_flight.cc)
add_library(insp::fleet_flight ALIAS insp_fleet_flight)
target_include_directories(insp_fleet_flight PUBLIC .)
target_link_libraries(insp_fleet_flight PUBLIC insp::server_flight PRIVATE insp::wire
                                        Threads::Threads)
insp_project_target(insp_fleet_flight)
