find_package(PkgConfig REQUIRED)
pkg_check_modules(ZMQ REQUIRED IMPORTED_TARGET libzmq)

# CurveZMQ key files, shared by inspectord and its clients.
add_library(insp_keys STATIC src/keys.cc)
add_library(insp::keys ALIAS insp_keys)
target_include_directories(insp_keys PUBLIC include)
target_link_libraries(insp_keys PRIVATE PkgConfig::ZMQ)
insp_project_target(insp_keys)
