find_package(PkgConfig REQUIRED)
find_package(TBB REQUIRED)
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)

# The model alone (dynamics, parameters): no solver, for simulator clients.
add_library(insp_mpc_model STATIC src/dynamics.cc src/parameters.cc)
add_library(insp::mpc_model ALIAS insp_mpc_model)
target_include_directories(insp_mpc_model PUBLIC include)
target_link_libraries(insp_mpc_model PUBLIC Eigen3::Eigen)
insp_project_target(insp_mpc_model)

add_library(insp_mpc STATIC src/controller.cc src/information_cost.cc src/problem.cc
                            src/solver_pool.cc src/static_optimizer.cc)
add_library(insp::mpc ALIAS insp_mpc)
target_include_directories(insp_mpc PUBLIC include PRIVATE src)
target_link_libraries(insp_mpc PUBLIC insp::mpc_model insp::geometry Eigen3::Eigen PRIVATE PkgConfig::IPOPT TBB::tbb Threads::Threads)
insp_project_target(insp_mpc)

if(INSP_BUILD_TESTS)
  foreach(name controller dynamics information_cost problem static_optimizer)
    insp_add_test(NAME mpc_${name}_test SOURCES test/${name}_test.cc LIBS insp::mpc)
  endforeach()
  target_include_directories(mpc_problem_test PRIVATE src)
  target_include_directories(mpc_controller_test PRIVATE src)  # internal::IpoptMutex
  # Its own main: the test binary is also the solver host it starts.
  add_executable(mpc_solver_pool_test test/solver_pool_test.cc)
  target_link_libraries(mpc_solver_pool_test PRIVATE insp::mpc GTest::gtest)
  insp_project_target(mpc_solver_pool_test)
  set_target_properties(mpc_solver_pool_test PROPERTIES RUNTIME_OUTPUT_DIRECTORY
                                                        ${CMAKE_BINARY_DIR}/tests)
  gtest_discover_tests(mpc_solver_pool_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endif()
