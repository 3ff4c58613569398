# Project-wide helpers: warning flags for our own targets and a one-line test registration.

# insp_project_target(<target>): warnings (as errors unless INSP_WERROR=OFF) for project code.
function(insp_project_target target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic
                                           $<$<CXX_COMPILER_ID:GNU>:-Wshadow=local>
                                           $<$<BOOL:${INSP_WERROR}>:-Werror>)
endfunction()

# insp_add_test(NAME <name> SOURCES <files...> LIBS <libs...>): a GoogleTest executable,
# discovered by CTest (one CTest entry per TEST()).
function(insp_add_test)
  cmake_parse_arguments(ARG "" "NAME" "SOURCES;LIBS" ${ARGN})
  add_executable(${ARG_NAME} ${ARG_SOURCES})
  target_link_libraries(${ARG_NAME} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main)
  insp_project_target(${ARG_NAME})
  set_target_properties(${ARG_NAME} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  gtest_discover_tests(${ARG_NAME} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endfunction()
