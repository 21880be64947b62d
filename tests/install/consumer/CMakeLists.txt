# A truck's software in miniature, built against the installed package. `truck` links only the
# localizer (PalletLocalizer::pallet: what a truck runs); `render_frame` links the renderer
# (PalletLocalizer::pallet_synth) to make the frame the truck reads.
cmake_minimum_required(VERSION 3.16)
project(PalletConsumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(PalletLocalizer REQUIRED)
add_executable(render_frame render_frame.cc)
target_link_libraries(render_frame PRIVATE PalletLocalizer::pallet_synth)
add_executable(truck truck.cc)
target_link_libraries(truck PRIVATE PalletLocalizer::pallet)
