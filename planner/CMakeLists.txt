find_package(nlohmann_json 3 REQUIRED)
find_library(GEOGRAPHICLIB_LIBRARY NAMES GeographicLib REQUIRED)

add_library(insp_planner STATIC src/export.cc src/fleet.cc src/options_json.cc src/path.cc src/planner.cc
                               src/set_cover.cc src/tour.cc src/tsp.cc)
add_library(insp::planner ALIAS insp_planner)
target_include_directories(insp_planner PUBLIC include PRIVATE src)
target_link_libraries(insp_planner
  PUBLIC insp::geometry Eigen3::Eigen
  PRIVATE nlohmann_json::nlohmann_json ${GEOGRAPHICLIB_LIBRARY} Threads::Threads)
insp_project_target(insp_planner)

if(INSP_BUILD_TESTS)
  foreach(name planner set_cover tsp tour reach export path fleet)
    insp_add_test(NAME planner_${name}_test SOURCES test/${name}_test.cc LIBS insp::planner)
  endforeach()
  target_link_libraries(planner_export_test PRIVATE nlohmann_json::nlohmann_json)
  target_include_directories(planner_tour_test PRIVATE src)
  target_include_directories(planner_reach_test PRIVATE src)
endif()
