cmake_minimum_required(VERSION 3.16)
project(PalletLocalizer VERSION 0.1.0 LANGUAGES CXX)

# Stereo EUR-pallet localizer: one core library (libpallet), the `pallet` program, the tests and
# the benchmarks. Everything comes from Debian packages found with find_package.

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(PALLET_BUILD_TESTS "Build the tests and benchmarks" ON)
option(PALLET_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
# libFuzzer targets of tests/fuzz (clang only, scripts/fuzz.sh): the library and the program are
# built with coverage for the fuzzer and with ASan and UBSan, the targets link libFuzzer.
option(PALLET_FUZZ "Build the libFuzzer targets (clang; with ASan and UBSan)" OFF)
option(BUILD_SHARED_LIBS "Build libpallet as a shared library" ON)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

include(GNUInstallDirs)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)

add_compile_options(-Wall -Wextra -Wpedantic)
# float-cast-overflow is not part of GCC's "undefined" (it is of clang's): a double too large for
# an int is undefined behaviour the tests must see too.
if(PALLET_SANITIZE OR PALLET_FUZZ)
  add_compile_options(-fsanitize=address,undefined,float-cast-overflow -fno-omit-frame-pointer
                      -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined,float-cast-overflow)
endif()
if(PALLET_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "PALLET_FUZZ needs clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++")
  endif()
  # Coverage instrumentation for the fuzzer everywhere; only the fuzz targets link its main.
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d videoio)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Ceres 2 REQUIRED)
find_package(PCL 1.12 REQUIRED COMPONENTS common sample_consensus search)
# PCL's segmentation component drags in VTK (through features); only its library is needed.
find_library(PCL_SEGMENTATION_LIBRARY NAMES pcl_segmentation HINTS ${PCL_LIBRARY_DIRS} REQUIRED)
# FLANN comes with PCL (its k-d trees); found here so a missing package fails at configure time.
find_package(flann 1.9 REQUIRED CONFIG)
find_package(yaml-cpp REQUIRED)
find_package(Threads REQUIRED)

# --- The libraries ----------------------------------------------------------------------------
# The truck links what it runs. `pallet` is the localizer: core (frames, poses, the rig, images),
# model (the EPAL pallet), stereo (the depth stage) and locate (the localizer's stages). The
# drop-off checks (`pallet_rack`), the live camera (`pallet_live`), the renderer (`pallet_synth`),
# the chessboard calibration (`pallet_calib`) and the evaluation harness (`pallet_eval`) are
# libraries of their own on top of it. Each is src/<dir>/ with its headers in include/pallet/<dir>/.
file(GLOB_RECURSE PALLET_HEADERS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/include/pallet/*.h)
set(PALLET_LIBRARIES)
# pallet_library(NAME DIRS dir... [PUBLIC lib...] [PRIVATE lib...])
function(pallet_library name)
  cmake_parse_arguments(PARSE_ARGV 1 arg "" "" "DIRS;PUBLIC;PRIVATE")
  set(sources)
  set(headers)
  foreach(dir ${arg_DIRS})
    file(GLOB dir_sources CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/${dir}/*.cc)
    file(GLOB dir_headers CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/${dir}/*.h
         ${PROJECT_SOURCE_DIR}/include/pallet/${dir}/*.h)
    list(APPEND sources ${dir_sources})
    list(APPEND headers ${dir_headers})
  endforeach()
  add_library(${name} ${sources} ${headers})
  add_library(PalletLocalizer::${name} ALIAS ${name})
  target_include_directories(${name} PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(${name} PUBLIC ${arg_PUBLIC} PRIVATE ${arg_PRIVATE})
  # Every symbol a library uses is its own or a dependency's: a layer that reached into one it
  # does not link (the localizer into the renderer) fails to link. (The sanitizers' runtimes are
  # linked into programs, not libraries.)
  if(BUILD_SHARED_LIBS AND NOT PALLET_SANITIZE AND NOT PALLET_FUZZ)
    target_link_options(${name} PRIVATE -Wl,--no-undefined)
  endif()
  # Installed, a library finds the ones it depends on beside it, wherever the prefix is.
  set_target_properties(${name} PROPERTIES VERSION ${PROJECT_VERSION}
                                           SOVERSION ${PROJECT_VERSION_MAJOR} INSTALL_RPATH "$ORIGIN")
  set(PALLET_LIBRARIES ${PALLET_LIBRARIES} ${name} PARENT_SCOPE)
endfunction()

pallet_library(pallet DIRS core model stereo locate
  PUBLIC opencv_core opencv_imgproc Eigen3::Eigen
  PRIVATE opencv_imgcodecs opencv_calib3d Ceres::ceres ${PCL_SEGMENTATION_LIBRARY} ${PCL_LIBRARIES}
          yaml-cpp)
target_include_directories(pallet SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
# The depth stage's kernels choose between values computed for every pixel (so their loops
# vectorise): floating-point operations there may run where their result is not used, which
# -fno-trapping-math allows (no operation's value changes; nothing here uses FP traps).
set_source_files_properties(${PROJECT_SOURCE_DIR}/src/stereo/disparity_sad.cc
                            ${PROJECT_SOURCE_DIR}/src/stereo/disparity_refine.cc
                            ${PROJECT_SOURCE_DIR}/src/stereo/disparity_validate.cc
                            PROPERTIES COMPILE_OPTIONS -fno-trapping-math)
pallet_library(pallet_rack DIRS rack PUBLIC pallet)
pallet_library(pallet_live DIRS live PUBLIC pallet PRIVATE opencv_videoio Threads::Threads)
pallet_library(pallet_synth DIRS synth PUBLIC pallet PRIVATE opencv_imgcodecs yaml-cpp)
pallet_library(pallet_calib DIRS calib PUBLIC pallet
  PRIVATE opencv_calib3d opencv_imgcodecs Threads::Threads)
pallet_library(pallet_eval DIRS eval PUBLIC pallet pallet_rack pallet_synth
  PRIVATE opencv_imgcodecs yaml-cpp Threads::Threads)

# --- The program ------------------------------------------------------------------------------
file(GLOB PALLET_APP_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/apps/*.cc)
add_executable(pallet_cli ${PALLET_APP_SOURCES})
set_target_properties(pallet_cli PROPERTIES OUTPUT_NAME pallet
                                            INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
target_link_libraries(pallet_cli PRIVATE ${PALLET_LIBRARIES} opencv_imgcodecs opencv_videoio)

# --- Install and export as a CMake package ----------------------------------------------------
include(CMakePackageConfigHelpers)
install(TARGETS ${PALLET_LIBRARIES} pallet_cli EXPORT PalletLocalizerTargets
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/pallet DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY calib/ DESTINATION ${CMAKE_INSTALL_DATADIR}/pallet/calib)
install(EXPORT PalletLocalizerTargets NAMESPACE PalletLocalizer::
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/PalletLocalizer)
configure_package_config_file(cmake/PalletLocalizerConfig.cmake.in
  ${PROJECT_BINARY_DIR}/PalletLocalizerConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/PalletLocalizer)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/PalletLocalizerConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/PalletLocalizerConfig.cmake
  ${PROJECT_BINARY_DIR}/PalletLocalizerConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/PalletLocalizer)

if(PALLET_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(PALLET_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
