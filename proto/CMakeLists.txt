find_package(Protobuf REQUIRED)

set(INSP_PROTOS insp/v1/common.proto insp/v1/world.proto insp/v1/planner.proto
                insp/v1/mission.proto insp/v1/health.proto)
add_library(insp_proto STATIC ${INSP_PROTOS})
add_library(insp::proto ALIAS insp_proto)
protobuf_generate(TARGET insp_proto LANGUAGE cpp IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
                  PROTOC_OUT_DIR ${CMAKE_CURRENT_BINARY_DIR})
# Generated code: the project's warning flags are not applied to it.
target_include_directories(insp_proto SYSTEM PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(insp_proto PUBLIC protobuf::libprotobuf)

# The messages ⇄ the domain types (events, obstacles, the Step protocol), shared by inspectord
# and its clients.
add_library(insp_wire STATIC wire/src/convert.cc)
add_library(insp::wire ALIAS insp_wire)
target_include_directories(insp_wire PUBLIC wire/include)
target_link_libraries(insp_wire PUBLIC insp::proto insp::mission_core)
insp_project_target(insp_wire)
if(INSP_BUILD_TESTS)
  insp_add_test(NAME wire_convert_test SOURCES wire/test/convert_test.cc LIBS insp::wire)
endif()

# The planner's options ⇄ their message (inspectord and insp; not the simulator clients).
add_library(insp_wire_planner STATIC wire/src/planner_convert.cc)
add_library(insp::wire_planner ALIAS insp_wire_planner)
target_link_libraries(insp_wire_planner PUBLIC insp::wire insp::planner)
insp_project_target(insp_wire_planner)

# The same messages for Python clients (examples/python): insp/v1/*_pb2.py under
# INSP_PYTHON_PROTO_DIR (build/python), generated at build time, never committed; for Debian's
# python3-protobuf, which matches this protoc.
protobuf_generate(LANGUAGE python OUT_VAR insp_proto_python_files PROTOS ${INSP_PROTOS}
                  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR} PROTOC_OUT_DIR ${INSP_PYTHON_PROTO_DIR})
add_custom_target(insp_proto_python ALL DEPENDS ${insp_proto_python_files})
if(INSP_BUILD_TESTS)
  # A reference for client authors: every service, method, message, field and value commented.
  add_test(NAME proto_comments
           COMMAND ${INSP_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test/comments_test.py
                   --protoc $<TARGET_FILE:protobuf::protoc> --proto-dir ${CMAKE_CURRENT_SOURCE_DIR}
                   ${INSP_PROTOS})
endif()
