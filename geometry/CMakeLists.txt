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

if(INSP_FUZZ)
  # The built-in airliner's corefinement takes no fuzz input and is by far the longest compile:
  # it is built without the sanitizers' instrumentation and debug information.
  set_source_files_properties(src/aircraft_mesh.cc PROPERTIES COMPILE_OPTIONS "-fno-sanitize=all;-g0;-O1")
endif()

# The program ReadMeshFile execs to read a point cloud in a fresh process (import_helper_main.cc);
# it is looked for next to the running program, else here (the test programs' folder differs).
add_executable(insp-import src/import_helper_main.cc)
target_link_libraries(insp-import PRIVATE insp_geometry)
insp_project_target(insp-import)
set_source_files_properties(src/mesh_io.cc PROPERTIES
  COMPILE_DEFINITIONS "INSP_IMPORT_HELPER_PATH=\"$<TARGET_FILE:insp-import>\"")

if(INSP_BUILD_TESTS)
  foreach(name camera coverage ellipsoid mesh_index mesh_io mesh_repair mvee observability point_cloud range_sensor ray_caster scenes simplify solid world)
    insp_add_test(NAME geometry_${name}_test SOURCES test/${name}_test.cc LIBS insp::geometry)
  endforeach()
  target_include_directories(geometry_point_cloud_test PRIVATE src)
  target_compile_definitions(geometry_mesh_io_test PRIVATE
    INSP_ASSIMP_MODELS="/usr/share/assimp/models")
endif()
