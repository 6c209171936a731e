# Test convention: every tests/<folder>/<unit>_test.cpp is one GoogleTest executable linked to
# voxcam_<folder> (and its dependencies). The label comes from the file name:
#   *_gpu_test.cpp -> gpu, *_accuracy_test.cpp -> accuracy, *_oracle_test.cpp -> oracle,
#   *_e2e_test.cpp -> e2e, anything else -> unit.
# GPU tests skip (GTEST_SKIP) without a device; oracle tests skip without LinuxCNC's rs274.
include(GoogleTest)

set(VOXCAM_TEST_DATA ${CMAKE_CURRENT_SOURCE_DIR}/data)
get_filename_component(VOXCAM_CORPUS ${PROJECT_SOURCE_DIR}/../shared/corpus ABSOLUTE)

function(voxcam_add_tests folder)
  file(GLOB tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/*_test.cpp)
  foreach(src IN LISTS tests)
    get_filename_component(name ${src} NAME_WE)
    set(label unit)
    foreach(l gpu accuracy oracle e2e)
      if(name MATCHES "_${l}_test$")
        set(label ${l})
      endif()
    endforeach()
    set(target test_${folder}_${name})
    add_executable(${target} ${src})
    target_link_libraries(${target} PRIVATE voxcam::${folder} voxcam_warnings voxcam_test_support
                          GTest::gtest GTest::gtest_main)
    target_compile_definitions(${target} PRIVATE VOXCAM_TEST_DATA="${VOXCAM_TEST_DATA}"
      VOXCAM_CORPUS="${VOXCAM_CORPUS}" VOXCAM_BINARY_DIR="${PROJECT_BINARY_DIR}")
    gtest_discover_tests(${target} PROPERTIES LABELS ${label} DISCOVERY_TIMEOUT 60
                         TEST_PREFIX "${folder}.")
  endforeach()
endfunction()

add_library(voxcam_test_support INTERFACE)
target_include_directories(voxcam_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})

foreach(folder core gcode planner simulator render scene relief sweep)
  voxcam_add_tests(${folder})
endforeach()
add_subdirectory(tools)
