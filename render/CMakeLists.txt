# voxcam_render: off-screen images (OSMesa) and the HTML report (DESIGN.md).
voxcam_library(render
  SOURCES
    renderer.cpp
    color_map.cpp
    scene_build.cpp
    views.cpp
    report_html.cpp
    report_job.cpp
    render_job.cpp
    job_common.cpp
  PUBLIC_DEPS voxcam::core)
# imgcodecs and OSMesa belong here only (DESIGN.md dependency boundary). opencv_core is public:
# images cross the API as cv::Mat.
target_link_libraries(voxcam_render PUBLIC voxcam::simulator voxcam::gcode opencv_core
  nlohmann_json::nlohmann_json PRIVATE opencv_imgcodecs opencv_imgproc PkgConfig::OSMESA CGAL::CGAL)
