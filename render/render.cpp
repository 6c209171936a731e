// voxcam_render: placeholder translation unit until its issue lands.
namespace voxcam::render {}
