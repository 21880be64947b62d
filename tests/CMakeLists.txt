# Every tests/<stage>/<name>_test.cc is one GoogleTest program; CTest names its tests
# "<stage>/<name>_test.<Suite>.<Test>", so `ctest -R synth/` runs one stage.
find_package(GTest REQUIRED)
include(GoogleTest)

file(GLOB PALLET_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*/*_test.cc)
# Programs whose tests share views rendered once per process run as one CTest test each, so the
# views are not rendered again for every test.
set(PALLET_SINGLE_PROCESS_TESTS calib_stereo_calibration_test apps_calibrate_cli_test
    apps_locate_cli_test)
foreach(test_source ${PALLET_TEST_SOURCES})
  get_filename_component(test_name ${test_source} NAME_WE)
  get_filename_component(test_dir ${test_source} DIRECTORY)
  get_filename_component(stage ${test_dir} NAME)
  set(target ${stage}_${test_name})
  add_executable(${target} ${test_source})
  target_link_libraries(${target} PRIVATE ${PALLET_LIBRARIES} opencv_imgcodecs opencv_calib3d opencv_videoio
    GTest::gtest_main)
  target_compile_definitions(${target} PRIVATE
    PALLET_SOURCE_DIR="${PROJECT_SOURCE_DIR}" PALLET_BINARY_DIR="${PROJECT_BINARY_DIR}")
  set_target_properties(${target} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
  if(target IN_LIST PALLET_SINGLE_PROCESS_TESTS)
    add_test(NAME ${stage}/${test_name} COMMAND ${target} WORKING_DIRECTORY ${PROJECT_BINARY_DIR})
  else()
    gtest_discover_tests(${target} TEST_PREFIX "${stage}/${test_name}." DISCOVERY_TIMEOUT 60
      WORKING_DIRECTORY ${PROJECT_BINARY_DIR})
  endif()
endforeach()

# The benchmarks and accuracy tables are programs run by hand on the release build; under the
# sanitizers they would measure nothing and only lengthen the build.
if(NOT PALLET_SANITIZE)
  add_subdirectory(bench)
endif()

# The installed CMake package works for a project outside this tree.
add_test(NAME install/find_package_consumer
         COMMAND ${CMAKE_COMMAND} -DBINARY_DIR=${PROJECT_BINARY_DIR} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
                 -DWORK_DIR=${PROJECT_BINARY_DIR}/install_test -DSANITIZE=${PALLET_SANITIZE} -P
                 ${CMAKE_CURRENT_SOURCE_DIR}/install/run_install_test.cmake)

# The configuration file's option table is what the options headers give (every field of every
# options struct, none left out when a field is added).
find_package(Python3 COMPONENTS Interpreter REQUIRED)
add_test(NAME locate/options_table_is_current
         COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/gen_options_table.py --check)
