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
