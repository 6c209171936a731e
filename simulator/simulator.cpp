// voxcam_simulator: placeholder translation unit until its issue lands.
namespace voxcam::simulator {}
