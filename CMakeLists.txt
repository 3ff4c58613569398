cmake_minimum_required(VERSION 3.25)
project(insp VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(INSP_BUILD_TESTS "Build the unit and integration tests" ON)
option(INSP_BUILD_BENCH "Build the benchmark programs" ON)
option(INSP_WERROR "Treat warnings in project code as errors" ON)
# libFuzzer targets (fuzz/): configure with clang (preset `fuzz`); every library is built with
# coverage instrumentation, AddressSanitizer and UBSan.
option(INSP_FUZZ "Build the libFuzzer targets (clang)" OFF)
if(INSP_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "INSP_FUZZ needs clang (cmake --preset fuzz)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(InspHelpers)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)

if(INSP_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
endif()

# Python for the example client and its test: Debian's, with python3-protobuf and python3-zmq
# (a python3 earlier on PATH, pyenv's say, has neither). The insp.v1 modules are generated into
# INSP_PYTHON_PROTO_DIR (target insp_proto_python).
set(INSP_PYTHON /usr/bin/python3 CACHE FILEPATH "Python 3 with python3-protobuf and python3-zmq")
set(INSP_PYTHON_PROTO_DIR ${PROJECT_BINARY_DIR}/python)

add_subdirectory(common)
add_subdirectory(proto)
add_subdirectory(geometry)
add_subdirectory(perception)
add_subdirectory(planner)
add_subdirectory(mpc)
add_subdirectory(mission)
add_subdirectory(service)
add_subdirectory(clients)
add_subdirectory(examples)
if(INSP_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(INSP_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(INSP_FUZZ)
  add_subdirectory(fuzz)
endif()

# Every program of the project may read a point cloud, which ReadMeshFile hands to insp-import
# (geometry/src/import_helper_main.cc): building any of them builds it too.
function(insp_programs_need_import_helper dir)
  get_property(targets DIRECTORY ${dir} PROPERTY BUILDSYSTEM_TARGETS)
  foreach(t IN LISTS targets)
    get_target_property(type ${t} TYPE)
    if(type STREQUAL "EXECUTABLE" AND NOT t STREQUAL "insp-import")
      add_dependencies(${t} insp-import)
    endif()
  endforeach()
  get_property(subdirs DIRECTORY ${dir} PROPERTY SUBDIRECTORIES)
  foreach(d IN LISTS subdirs)
    insp_programs_need_import_helper(${d})
  endforeach()
endfunction()
if(NOT INSP_FUZZ)
  insp_programs_need_import_helper(${PROJECT_SOURCE_DIR})
endif()
