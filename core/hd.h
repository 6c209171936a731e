#pragma once
// VOXCAM_HD marks element math that runs on both host and device (pbrt-v4 style): the CPU loop
// and the CUDA kernel call the same function, so the two backends cannot drift apart.
#if defined(__CUDACC__)
#define VOXCAM_HD __host__ __device__
#define VOXCAM_HD_INLINE __host__ __device__ __forceinline__
#else
#define VOXCAM_HD
#define VOXCAM_HD_INLINE inline
#endif
