# voxcam_relief: image → relief surface → inverse-offset CL points → flat or 4-axis Toolpath
# (issue 7). Its own library because image decoding links OpenCV imgcodecs, which voxcam_planner
# must not (DESIGN.md dependency boundary); the benchmark links only voxcam_relief_core, the part
# after decoding, so it still travels to the device machine without imgcodecs.
voxcam_library(relief_core
  SOURCES
    gray.cpp
    smoothing.cpp
    heights.cpp
    arch.cpp
    bspline_surface.cpp
    field_grid.cpp
    grid_drop.cpp
    chord_step.cpp
    flat_cl.cpp
    cylinder_cl.cpp
    cylinder_mesh.cpp
    relief_roughing.cpp
    relief_link.cpp
    relief_part.cpp
    relief_pipeline.cpp
  PUBLIC_DEPS voxcam::planner voxcam::gcode voxcam::core Eigen3::Eigen opencv_imgproc opencv_core
    nlohmann_json::nlohmann_json)
voxcam_library(relief
  SOURCES
    image_header.cpp
    image_load.cpp
    relief_job.cpp
  PUBLIC_DEPS voxcam::relief_core opencv_imgcodecs opencv_imgproc opencv_core nlohmann_json::nlohmann_json)
