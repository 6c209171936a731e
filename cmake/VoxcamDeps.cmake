# Third-party dependencies, all from Debian packages (tools/setup installs them).
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(assimp REQUIRED)
find_package(CGAL REQUIRED)
# OpenCV: Debian splits it per module and only the heavy libopencv-dev meta package ships the
# CMake config, so the three modules we use are found directly (imgcodecs: render/ and relief only).
find_path(OPENCV_INCLUDE_DIR opencv2/core.hpp PATH_SUFFIXES opencv4 REQUIRED)
foreach(m core imgproc imgcodecs)
  find_library(OPENCV_${m}_LIBRARY opencv_${m} REQUIRED)
  add_library(opencv_${m} UNKNOWN IMPORTED)
  set_target_properties(opencv_${m} PROPERTIES IMPORTED_LOCATION ${OPENCV_${m}_LIBRARY}
    INTERFACE_INCLUDE_DIRECTORIES ${OPENCV_INCLUDE_DIR})
endforeach()
find_package(PkgConfig REQUIRED)
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
find_package(Threads REQUIRED)

add_library(voxcam_openmp INTERFACE)
if(VOXCAM_OPENMP)
  find_package(OpenMP REQUIRED COMPONENTS CXX)
  target_link_libraries(voxcam_openmp INTERFACE OpenMP::OpenMP_CXX)
  target_compile_definitions(voxcam_openmp INTERFACE VOXCAM_HAVE_OPENMP=1)
endif()

if(VOXCAM_TESTS)
  find_package(GTest REQUIRED)
endif()
if(VOXCAM_BENCH)
  find_package(benchmark QUIET)
endif()
