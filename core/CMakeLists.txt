# voxcam_core: math, errors, progress, backend selection, Mesh (+CGAL checks), SdfGrid, HeightMap,
# Cutter. Depends on nothing else of voxcam.
voxcam_library(core
  SOURCES
    errors.cpp
    file_io.cpp
    surface_solid.cpp
    memory.cpp
    progress.cpp
    parallel.cpp
    mesh.cpp
    mesh_check.cpp
    mesh_query.cpp
    sdf_grid.cpp
    sdf_sample.cpp
    height_map.cpp
    cutter.cpp
    tool_library.cpp
    blank_spec.cpp
    units.cpp
    voxelize.cpp
    marching_cubes.cpp
  PUBLIC_DEPS Eigen3::Eigen voxcam_openmp voxcam_cuda_flags
  PRIVATE_DEPS assimp::assimp CGAL::CGAL nlohmann_json::nlohmann_json)
# voxelize.cpp's lane helpers pass GCC vector-extension values (32 bytes) by value; GCC and clang warn that
# the ABI of such calls differs without AVX. They are internal and inlined: no ABI is crossed.
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set_source_files_properties(voxelize.cpp PROPERTIES COMPILE_OPTIONS -Wno-psabi)
endif()
if(VOXCAM_HAVE_CUDA)
  target_sources(voxcam_core PRIVATE parallel_cuda.cu sdf_sample_cuda.cu)
  target_sources(voxcam_core PRIVATE voxelize_cuda.cu)
  set_source_files_properties(voxelize_cuda.cu PROPERTIES COMPILE_OPTIONS --fmad=false)
  # No FMA contraction in the sampling kernel, so it matches the CPU reference bit for bit.
  set_source_files_properties(sdf_sample_cuda.cu PROPERTIES COMPILE_OPTIONS --fmad=false)
endif()
