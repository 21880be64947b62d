# libFuzzer targets (PALLET_FUZZ=ON, clang): every tests/fuzz/<name>_fuzz.cc is one program
# bin/<name>_fuzz for one parser of user input. scripts/fuzz.sh builds them, prepares their seed
# corpora from the project's own files and runs one; a crash, a leak, UB, an exception other than
# the parser's documented ones or a slow input is a finding.
file(GLOB PALLET_FUZZ_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_fuzz.cc)
foreach(fuzz_source ${PALLET_FUZZ_SOURCES})
  get_filename_component(fuzz_name ${fuzz_source} NAME_WE)
  add_executable(${fuzz_name} ${fuzz_source})
  target_link_libraries(${fuzz_name} PRIVATE ${PALLET_LIBRARIES} opencv_imgcodecs)
  target_link_options(${fuzz_name} PRIVATE -fsanitize=fuzzer)
  target_compile_definitions(${fuzz_name} PRIVATE PALLET_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()

# The program's frame input (pairs and side-by-side frames read from files, --expect-mm) is not
# part of the library: its target compiles it.
target_sources(frame_input_fuzz PRIVATE ${PROJECT_SOURCE_DIR}/src/apps/frame_input.cc
                                        ${PROJECT_SOURCE_DIR}/src/apps/args.cc)
target_include_directories(frame_input_fuzz PRIVATE ${PROJECT_SOURCE_DIR}/src/apps)
target_sources(volume_fuzz PRIVATE ${PROJECT_SOURCE_DIR}/src/apps/frame_input.cc
                                   ${PROJECT_SOURCE_DIR}/src/apps/args.cc)
target_include_directories(volume_fuzz PRIVATE ${PROJECT_SOURCE_DIR}/src/apps)

# Writes the frame seeds of localize_fuzz and frame_input_fuzz from rendered frames.
add_executable(fuzz_seeds fuzz_seeds.cc)
target_link_libraries(fuzz_seeds PRIVATE opencv_core opencv_imgproc opencv_imgcodecs)
