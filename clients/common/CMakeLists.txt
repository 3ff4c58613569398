find_package(PkgConfig REQUIRED)
pkg_check_modules(ZMQ REQUIRED IMPORTED_TARGET libzmq)

# The clients' side of the protocol: protobuf envelopes over ZeroMQ with Lazy Pirate retries.
add_library(insp_client STATIC rpc_client.cc)
add_library(insp::client ALIAS insp_client)
target_include_directories(insp_client PUBLIC .)
target_link_libraries(insp_client PUBLIC insp::proto PRIVATE insp::keys PkgConfig::ZMQ)
insp_project_target(insp_client)
