# voxcam_planner: voxelized part → height maps → gouge-free raster paths → Toolpath (DESIGN.md).
voxcam_library(planner
  SOURCES
    machining_plane.cpp
    path_template.cpp
    gouge_free.cpp
    roughing.cpp
    linking.cpp
    mesh_drop.cpp
    plan_job.cpp
    steep_shallow.cpp
    test_parts.cpp
  PUBLIC_DEPS voxcam::core)
target_link_libraries(voxcam_planner PUBLIC voxcam::gcode)
# The exact mesh drop (mesh_drop_math.h) gives the same bits on host and device: no FMA
# contraction on either side (the kernel is built with --fmad=false below). No errno from sqrt
# (nothing reads it) lets gcc inline sqrtsd without the libm fallback: same results, ~1% faster.
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set_source_files_properties(mesh_drop.cpp PROPERTIES COMPILE_OPTIONS "-ffp-contract=off;-fno-math-errno")
endif()
if(VOXCAM_HAVE_CUDA)
  target_sources(voxcam_planner PRIVATE raycast_cuda.cu gouge_free_cuda.cu mesh_drop_cuda.cu)
  target_sources(voxcam_planner PRIVATE gouge_free_cuda_host.cpp)  # the .cu's OpenMP host loops
  set_source_files_properties(raycast_cuda.cu gouge_free_cuda.cu mesh_drop_cuda.cu
                              PROPERTIES COMPILE_OPTIONS --fmad=false)
  # The kernels' host side sees core/math.h (Eigen, std::numbers): C++20 for CUDA too.
  set_property(TARGET voxcam_planner PROPERTY CUDA_STANDARD 20)
endif()
add_subdirectory(relief)
