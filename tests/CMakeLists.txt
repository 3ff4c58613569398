# Integration tests of the command-line tools, over real processes and files.
add_test(NAME cli_world_info
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli_world_test.sh $<TARGET_FILE:insp>
                 ${CMAKE_CURRENT_BINARY_DIR}/cli_world)
set_tests_properties(cli_world_info PROPERTIES TIMEOUT 300)

# Every file of assimp-testmodels loads or gets a clear error; none crashes or hangs.
add_test(NAME assimp_testmodels_sweep
         COMMAND ${CMAKE_SOURCE_DIR}/bench/assimp_sweep.sh $<TARGET_FILE:insp>
                 ${CMAKE_CURRENT_BINARY_DIR}/assimp_sweep.json)
set_tests_properties(assimp_testmodels_sweep PROPERTIES TIMEOUT 1200)
