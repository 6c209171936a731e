# Compile options as INTERFACE targets, linked privately by every voxcam library.
add_library(voxcam_warnings INTERFACE)
add_library(voxcam::warnings ALIAS voxcam_warnings)
target_compile_options(voxcam_warnings INTERFACE
  $<$<COMPILE_LANGUAGE:CXX>:-Wall -Wextra -Wpedantic -Wshadow=local -Wnon-virtual-dtor
    -Wno-missing-field-initializers>
  # Host code in .cu files is built without -fopenmp: its omp pragmas are serial there by design.
  $<$<COMPILE_LANGUAGE:CUDA>:-Xcompiler=-Wall,-Wno-unknown-pragmas>)

# Common language level and defaults for every voxcam target.
add_library(voxcam_options INTERFACE)
add_library(voxcam::options ALIAS voxcam_options)
target_compile_features(voxcam_options INTERFACE cxx_std_20)
target_include_directories(voxcam_options INTERFACE ${PROJECT_SOURCE_DIR})
target_compile_definitions(voxcam_options INTERFACE VOXCAM_VERSION="${PROJECT_VERSION}"
  VOXCAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# Sanitizers (asan preset): an INTERFACE target so that only our targets get them.
add_library(voxcam_sanitize INTERFACE)
if(VOXCAM_SANITIZE)
  target_compile_options(voxcam_sanitize INTERFACE
    $<$<COMPILE_LANGUAGE:CXX>:-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined>)
  target_link_options(voxcam_sanitize INTERFACE -fsanitize=address,undefined)
endif()
target_link_libraries(voxcam_options INTERFACE voxcam_sanitize)

# voxcam_library(NAME SOURCES... [DEPS ...]) — one library per folder with the common targets.
function(voxcam_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(voxcam_${name} STATIC ${ARG_SOURCES})
  add_library(voxcam::${name} ALIAS voxcam_${name})
  target_link_libraries(voxcam_${name} PUBLIC voxcam_options ${ARG_PUBLIC_DEPS}
                        PRIVATE voxcam_warnings ${ARG_PRIVATE_DEPS})
  set_target_properties(voxcam_${name} PROPERTIES POSITION_INDEPENDENT_CODE ON)
endfunction()
