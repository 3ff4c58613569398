find_package(PkgConfig REQUIRED)
find_package(TBB REQUIRED)
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)

add_library(insp_mpc STATIC src/controller.cc src/dynamics.cc src/information_cost.cc src/parameters.cc
                            src/problem.cc src/static_optimizer.cc)
add_library(insp::mpc ALIAS insp_mpc)
target_include_directories(insp_mpc PUBLIC include PRIVATE src)
target_link_libraries(insp_mpc PUBLIC insp::geometry Eigen3::Eigen PRIVATE PkgConfig::IPOPT TBB::tbb Threads::Threads)
insp_project_target(insp_mpc)

if(INSP_BUILD_TESTS)
  foreach(name controller dynamics information_cost problem static_optimizer)
    insp_add_test(NAME mpc_${name}_test SOURCES test/${name}_test.cc LIBS insp::mpc)
  endforeach()
  target_include_directories(mpc_problem_test PRIVATE src)
endif()
