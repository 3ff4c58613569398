find_package(nlohmann_json 3 REQUIRED)

# Integration tests of the command-line tools, over real processes and files.
add_test(NAME cli_world_info
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli_world_test.sh $<TARGET_FILE:insp>
                 ${CMAKE_CURRENT_BINARY_DIR}/cli_world)
set_tests_properties(cli_world_info PROPERTIES TIMEOUT 300)

# Every file of assimp-testmodels loads or gets a clear error; none crashes or hangs.
add_test(NAME assimp_testmodels_sweep
         COMMAND ${CMAKE_SOURCE_DIR}/bench/assimp_sweep.sh $<TARGET_FILE:insp>
                 ${CMAKE_CURRENT_BINARY_DIR}/assimp_sweep.json)
set_tests_properties(assimp_testmodels_sweep PROPERTIES TIMEOUT 1200)

# inspectord over real sockets (one server per test process; see the file).
add_executable(service_socket_test service_socket_test.cc)
find_package(PkgConfig REQUIRED)
pkg_check_modules(ZMQ REQUIRED IMPORTED_TARGET libzmq)
target_link_libraries(service_socket_test PRIVATE insp::client nlohmann_json::nlohmann_json PkgConfig::ZMQ
                                                  Eigen3::Eigen
                                                  GTest::gtest GTest::gtest_main Threads::Threads)
insp_project_target(service_socket_test)
target_compile_definitions(service_socket_test PRIVATE INSPECTORD="$<TARGET_FILE:inspectord>"
                                                       INSP_SIM="$<TARGET_FILE:insp-sim>")
set_target_properties(service_socket_test PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
add_dependencies(service_socket_test inspectord insp-sim)
# One process for the whole file: the tests share the server and end with its SIGTERM.
add_test(NAME service_socket_test COMMAND service_socket_test)
set_tests_properties(service_socket_test PROPERTIES TIMEOUT 300)

# CurveZMQ: keys from insp keys new, allowed and refused clients, the ws endpoint, bad settings.
add_executable(curve_auth_test curve_auth_test.cc)
target_link_libraries(curve_auth_test PRIVATE insp::client insp::keys GTest::gtest GTest::gtest_main
                                              Threads::Threads)
insp_project_target(curve_auth_test)
target_compile_definitions(curve_auth_test PRIVATE INSPECTORD="$<TARGET_FILE:inspectord>"
                                                   INSP="$<TARGET_FILE:insp>")
set_target_properties(curve_auth_test PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
add_dependencies(curve_auth_test inspectord insp)
add_test(NAME curve_auth_test COMMAND curve_auth_test)
set_tests_properties(curve_auth_test PROPERTIES TIMEOUT 120)

# Limits: mesh size, sessions per client, requests in flight per session.
add_executable(limits_test limits_test.cc)
target_link_libraries(limits_test PRIVATE insp::client PkgConfig::ZMQ GTest::gtest GTest::gtest_main
                                          Threads::Threads)
insp_project_target(limits_test)
target_compile_definitions(limits_test PRIVATE INSPECTORD="$<TARGET_FILE:inspectord>")
set_target_properties(limits_test PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
add_dependencies(limits_test inspectord)
add_test(NAME limits_test COMMAND limits_test)
set_tests_properties(limits_test PROPERTIES TIMEOUT 120)

# insp against inspectord: plan --server, mission start, mission report.
add_test(NAME cli_server
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli_server_test.sh $<TARGET_FILE:insp>
                 $<TARGET_FILE:inspectord> ${CMAKE_CURRENT_BINARY_DIR}/cli_server)
set_tests_properties(cli_server PROPERTIES TIMEOUT 120)

# The browser GUI end to end in Debian's Chromium, driven by Playwright (clients/gui's npm
# packages, installed from its lockfile by deploy/install-deps.sh).
add_test(NAME gui_browser
         COMMAND node ${PROJECT_SOURCE_DIR}/clients/gui/test/gui_test.mjs
                 --bin $<TARGET_FILE_DIR:inspectord> --out ${CMAKE_CURRENT_BINARY_DIR}/gui)
set_tests_properties(gui_browser PROPERTIES TIMEOUT 600)

# The mission log: kill -9 mid-mission and resume (insp-sim and server-simulated), bad logs.
add_executable(resume_test resume_test.cc)
target_link_libraries(resume_test PRIVATE insp::client insp::mission_log nlohmann_json::nlohmann_json
                                          GTest::gtest GTest::gtest_main Threads::Threads)
insp_project_target(resume_test)
target_compile_definitions(resume_test PRIVATE INSPECTORD="$<TARGET_FILE:inspectord>"
                                               INSP_SIM="$<TARGET_FILE:insp-sim>")
set_target_properties(resume_test PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
add_dependencies(resume_test inspectord insp-sim)
add_test(NAME resume_test COMMAND resume_test)
set_tests_properties(resume_test PROPERTIES TIMEOUT 300)
