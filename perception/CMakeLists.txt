add_library(insp_perception STATIC
  src/clustering.cc
  src/obstacle_fit.cc
  src/obstacle_map.cc
  src/structure_filter.cc
  src/voxel_grid.cc)
add_library(insp::perception ALIAS insp_perception)
target_include_directories(insp_perception PUBLIC include PRIVATE src)
target_link_libraries(insp_perception PUBLIC insp::geometry Eigen3::Eigen)
insp_project_target(insp_perception)

if(INSP_BUILD_TESTS)
  foreach(name clustering obstacle_fit obstacle_map structure_filter voxel_grid)
    insp_add_test(NAME perception_${name}_test SOURCES test/${name}_test.cc LIBS insp::perception)
  endforeach()
endif()
