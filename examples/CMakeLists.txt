# Example clients of inspectord's API (docs/api.md), each run as a test against a real server.

if(INSP_BUILD_TESTS)
  # The Python client: a mesh file uploaded in parts, planned with a camera of its own, exported
  # as a QGroundControl .plan; an option out of range is an error naming it.
  add_test(NAME python_client_example
           COMMAND ${INSP_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/python/inspect_client_test.py
                   --inspectord $<TARGET_FILE:inspectord>
                   --client ${CMAKE_CURRENT_SOURCE_DIR}/python/inspect_client.py
                   --pythonpath ${INSP_PYTHON_PROTO_DIR}
                   --work ${CMAKE_CURRENT_BINARY_DIR}/python_client)
  set_tests_properties(python_client_example PROPERTIES TIMEOUT 120)
endif()
