find_package(nlohmann_json 3 REQUIRED)

add_library(insp_mission STATIC src/executive.cc src/run.cc src/simulator.cc)
add_library(insp::mission ALIAS insp_mission)
target_include_directories(insp_mission PUBLIC include PRIVATE src)
target_link_libraries(insp_mission PUBLIC insp::planner insp::mpc insp::geometry Eigen3::Eigen
                                   PRIVATE nlohmann_json::nlohmann_json)
insp_project_target(insp_mission)

if(INSP_BUILD_TESTS)
  foreach(name simulator executive)
    insp_add_test(NAME mission_${name}_test SOURCES test/${name}_test.cc LIBS insp::mission)
  endforeach()
  target_link_libraries(mission_executive_test PRIVATE nlohmann_json::nlohmann_json)
endif()
