// voxcam_planner: placeholder translation unit until its issue lands.
namespace voxcam::planner {}
