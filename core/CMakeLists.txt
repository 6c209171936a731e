# voxcam_core: math, errors, progress, backend selection, Mesh (+CGAL checks), SdfGrid, HeightMap,
# Cutter. Depends on nothing else of voxcam.
voxcam_library(core
  SOURCES
    errors.cpp
    memory.cpp
    progress.cpp
    parallel.cpp
    mesh.cpp
    mesh_check.cpp
    mesh_query.cpp
    sdf_grid.cpp
    height_map.cpp
    cutter.cpp
  PUBLIC_DEPS Eigen3::Eigen voxcam_openmp voxcam_cuda_flags
  PRIVATE_DEPS assimp::assimp CGAL::CGAL nlohmann_json::nlohmann_json)
if(VOXCAM_HAVE_CUDA)
  target_sources(voxcam_core PRIVATE parallel_cuda.cu)
endif()
