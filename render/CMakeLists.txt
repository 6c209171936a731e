# voxcam_render: see DESIGN.md. Placeholder until its issue lands.
voxcam_library(render
  SOURCES
    render.cpp
  PUBLIC_DEPS voxcam::core)
# imgcodecs and OSMesa belong here only (DESIGN.md dependency boundary).
target_link_libraries(voxcam_render PUBLIC voxcam::simulator PRIVATE opencv_imgcodecs opencv_imgproc PkgConfig::OSMESA)
