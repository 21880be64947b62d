# Installs the build into a fresh prefix, then configures, builds and runs the consumer
# project against it. Called by CTest with BINARY_DIR, SOURCE_DIR and WORK_DIR.
file(REMOVE_RECURSE "${WORK_DIR}")
execute_process(COMMAND ${CMAKE_COMMAND} --install "${BINARY_DIR}" --prefix "${WORK_DIR}/prefix"
                RESULT_VARIABLE rc OUTPUT_QUIET)
if(rc)
  message(FATAL_ERROR "cmake --install failed: ${rc}")
endif()
foreach(header pallet/core/stereo_rig.h pallet/model/eur_pallet.h pallet/locate/localizer.h
       pallet/synth/renderer.h)
  if(NOT EXISTS "${WORK_DIR}/prefix/include/${header}")
    message(FATAL_ERROR "header ${header} was not installed")
  endif()
endforeach()
# A sanitized library needs a sanitized program.
set(flags "")
if(SANITIZE)
  set(sanitizers "address,undefined,float-cast-overflow")  # as the top CMakeLists.txt has them
  set(flags "-DCMAKE_CXX_FLAGS=-fsanitize=${sanitizers}"
            "-DCMAKE_EXE_LINKER_FLAGS=-fsanitize=${sanitizers}")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} -S "${SOURCE_DIR}/tests/install/consumer"
                -B "${WORK_DIR}/consumer" -DCMAKE_PREFIX_PATH=${WORK_DIR}/prefix
                -DCMAKE_BUILD_TYPE=Release ${flags} RESULT_VARIABLE rc OUTPUT_VARIABLE out
                ERROR_VARIABLE out)
if(rc)
  message(FATAL_ERROR "configuring the consumer failed:\n${out}")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} --build "${WORK_DIR}/consumer" RESULT_VARIABLE rc
                OUTPUT_VARIABLE out ERROR_VARIABLE out)
if(rc)
  message(FATAL_ERROR "building the consumer failed:\n${out}")
endif()
# The renderer's program writes a frame; the truck's program, linked to the localizer alone,
# finds the pallet in it.
execute_process(COMMAND "${WORK_DIR}/consumer/render_frame" "${WORK_DIR}/frame" RESULT_VARIABLE rc
                OUTPUT_VARIABLE out ERROR_VARIABLE out)
if(rc)
  message(FATAL_ERROR "render_frame failed: ${out}")
endif()
execute_process(COMMAND "${WORK_DIR}/consumer/truck" "${WORK_DIR}/frame" RESULT_VARIABLE rc
                OUTPUT_VARIABLE out ERROR_VARIABLE out)
if(rc)
  message(FATAL_ERROR "the truck program failed: ${out}")
endif()
message(STATUS "${out}")
