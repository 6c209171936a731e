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
    span_edge.cpp
    flat_cl.cpp
    cylinder_cl.cpp
    cylinder_mesh.cpp
    relief_roughing.cpp
    relief_link.cpp
    relief_part.cpp
    relief_pipeline.cpp
  PUBLIC_DEPS voxcam::planner voxcam::gcode voxcam::core Eigen3::Eigen opencv_imgproc opencv_core
    nlohmann_json::nlohmann_json)
# The job (image file -> G-code) without imgcodecs: PNG decodes through libpng (image_png.h), other
# formats through a registered decoder or the voxcam-imgcodecs.so module (image_load.h). The CLI
# links this one, so `voxcam` starts without imgcodecs' ~150 shared libraries.
find_package(PNG REQUIRED)
voxcam_library(relief_job
  SOURCES
    image_header.cpp
    image_png.cpp
    image_load.cpp
    module_load.cpp
    relief_job.cpp
  PUBLIC_DEPS voxcam::relief_core opencv_imgproc opencv_core nlohmann_json::nlohmann_json
  PRIVATE_DEPS PNG::PNG ${CMAKE_DL_LIBS})
# voxcam::relief = the job with OpenCV imgcodecs linked in (tests, fuzzing, a CLI built without
# modules): image_codec_opencv.cpp registers the decoder from each program that links it.
add_library(voxcam_relief INTERFACE)
add_library(voxcam::relief ALIAS voxcam_relief)
target_sources(voxcam_relief INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/image_codec_opencv.cpp)
target_link_libraries(voxcam_relief INTERFACE voxcam_relief_job opencv_imgcodecs opencv_core)
# The module beside the CLI: OpenCV only.
add_library(voxcam_imgcodecs_module MODULE image_codec_module.cpp)
target_link_libraries(voxcam_imgcodecs_module PRIVATE voxcam_options voxcam_warnings
  opencv_imgcodecs opencv_core)
set_target_properties(voxcam_imgcodecs_module PROPERTIES PREFIX "" OUTPUT_NAME voxcam-imgcodecs
  LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tools)
