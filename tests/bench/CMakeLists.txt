# Benchmarks are programs, not tests: run them by hand or from scripts/bench.sh and record their
# output in docs/RESULTS.md with the command.
find_package(benchmark REQUIRED)
file(GLOB PALLET_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cc)
foreach(bench_source ${PALLET_BENCH_SOURCES})
  get_filename_component(bench_name ${bench_source} NAME_WE)
  add_executable(${bench_name} ${bench_source})
  target_link_libraries(${bench_name} PRIVATE ${PALLET_LIBRARIES} opencv_calib3d benchmark::benchmark)
  target_compile_definitions(${bench_name} PRIVATE PALLET_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()

# Plain programs that print tables (accuracy against ground truth).
file(GLOB PALLET_TABLE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_table.cc)
foreach(table_source ${PALLET_TABLE_SOURCES})
  get_filename_component(table_name ${table_source} NAME_WE)
  add_executable(${table_name} ${table_source})
  target_link_libraries(${table_name} PRIVATE ${PALLET_LIBRARIES} opencv_imgproc opencv_imgcodecs opencv_calib3d opencv_videoio)
  target_compile_definitions(${table_name} PRIVATE PALLET_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()
