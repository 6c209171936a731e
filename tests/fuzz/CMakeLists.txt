# libFuzzer targets (issue 10), built only with -DVOXCAM_FUZZ=ON and clang (tools/fuzz configures
# build/fuzz that way and runs each for a bounded time on its corpus in tests/fuzz/corpus/<target>).
# Every voxcam library of this build gets coverage instrumentation plus ASan and UBSan through the
# voxcam_sanitize INTERFACE target (cmake/VoxcamWarnings.cmake); the targets link the fuzzer main.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "VOXCAM_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
endif()
target_compile_options(voxcam_sanitize INTERFACE
  $<$<COMPILE_LANGUAGE:CXX>:-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
    -fno-omit-frame-pointer>)
target_link_options(voxcam_sanitize INTERFACE -fsanitize=address,undefined)

# voxcam_fuzz(NAME LIBS...): tests/fuzz/NAME.cpp linked to the given voxcam libraries.
function(voxcam_fuzz name)
  add_executable(${name} ${CMAKE_CURRENT_SOURCE_DIR}/${name}.cpp)
  target_link_libraries(${name} PRIVATE ${ARGN} voxcam_options voxcam_warnings)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
endfunction()

voxcam_fuzz(fuzz_gcode voxcam::gcode)
voxcam_fuzz(fuzz_mesh voxcam::core)
voxcam_fuzz(fuzz_strings voxcam::core)
if(TARGET voxcam_scene AND TARGET voxcam_simulator)
  voxcam_fuzz(fuzz_scene_json voxcam::scene voxcam::simulator)
endif()
if(TARGET voxcam_relief)
  voxcam_fuzz(fuzz_image voxcam::relief)
endif()
