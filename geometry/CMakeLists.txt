find_package(CGAL 5.5 REQUIRED)
find_package(fcl 0.7 REQUIRED)
find_package(assimp REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(embree 3 REQUIRED)

add_library(insp_geometry STATIC
  src/aircraft_mesh.cc
  src/camera.cc
  src/coverage.cc
  src/ellipsoid.cc
  src/mesh.cc
  src/mesh_index.cc
  src/mesh_io.cc
  src/mesh_repair.cc
  src/mvee.cc
  src/observability.cc
  src/point_cloud.cc
  src/range_sensor.cc
  src/ray_caster.cc
  src/scenes.cc
  src/simplify.cc
  src/solid.cc
  src/world.cc)
add_library(insp::geometry ALIAS insp_geometry)
target_include_directories(insp_geometry PUBLIC include PRIVATE src)
target_link_libraries(insp_geometry
  PUBLIC Eigen3::Eigen
  PRIVATE CGAL::CGAL fcl assimp::assimp yaml-cpp embree Threads::Threads)
insp_project_target(insp_geometry)

if(INSP_BUILD_TESTS)
  foreach(name camera coverage ellipsoid mesh_index mesh_io mesh_repair mvee observability point_cloud range_sensor ray_caster scenes simplify solid world)
    insp_add_test(NAME geometry_${name}_test SOURCES test/${name}_test.cc LIBS insp::geometry)
  endforeach()
  target_compile_definitions(geometry_mesh_io_test PRIVATE
    INSP_ASSIMP_MODELS="/usr/share/assimp/models")
endif()
