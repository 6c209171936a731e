// The analytic removal cases of removal_test.cpp (dimple, slots, ring groove, helix, 4-axis
// groove, volumes, attribution, findings) on the CUDA backend: suite RemovalCuda, label gpu,
// skipped without a device.
#define VOXCAM_REMOVAL_TEST_CUDA 1
#include "removal_test.cpp"
