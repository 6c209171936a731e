# CUDA is optional. AUTO builds kernels when nvcc is found; ON requires it; OFF never builds them.
# Kernels are compiled for sm_90 (Hopper) plus compute_90 PTX so newer cards JIT them.
set(VOXCAM_HAVE_CUDA OFF)
if(NOT VOXCAM_CUDA STREQUAL "OFF")
  if(NOT CMAKE_CUDA_COMPILER AND EXISTS /usr/local/cuda/bin/nvcc)
    set(CMAKE_CUDA_COMPILER /usr/local/cuda/bin/nvcc)
  endif()
  include(CheckLanguage)
  check_language(CUDA)
  if(CMAKE_CUDA_COMPILER)
    if(NOT DEFINED CMAKE_CUDA_ARCHITECTURES)
      set(CMAKE_CUDA_ARCHITECTURES 90)
    endif()
    enable_language(CUDA)
    find_package(CUDAToolkit REQUIRED)
    # Shared headers (core/math.h) use C++20 (std::numbers); nvcc compiles them as C++20 too.
    # CMake 3.25 does not know nvcc 13's features, so the flag is given directly.
    target_compile_options(voxcam_options INTERFACE $<$<COMPILE_LANGUAGE:CUDA>:-std=c++20>)
    set(VOXCAM_HAVE_CUDA ON)
    message(STATUS "voxcam: CUDA kernels ON (${CMAKE_CUDA_COMPILER}, arch ${CMAKE_CUDA_ARCHITECTURES})")
  elseif(VOXCAM_CUDA STREQUAL "ON")
    message(FATAL_ERROR "VOXCAM_CUDA=ON but no CUDA compiler was found")
  else()
    message(STATUS "voxcam: CUDA not found, CPU only")
  endif()
endif()

add_library(voxcam_cuda_flags INTERFACE)
if(VOXCAM_HAVE_CUDA)
  target_compile_definitions(voxcam_cuda_flags INTERFACE VOXCAM_HAVE_CUDA=1)
  # Line info only where someone debugs or profiles (it made the measurement kernel's fatbin
  # 8.5 MB instead of 0.5 MB, and the device bundle is limited to 60 MB); fatbins compressed for
  # size either way.
  target_compile_options(voxcam_cuda_flags INTERFACE
    $<$<COMPILE_LANGUAGE:CUDA>:--expt-relaxed-constexpr --extended-lambda --compress-mode=size>
    $<$<AND:$<COMPILE_LANGUAGE:CUDA>,$<CONFIG:Debug,RelWithDebInfo>>:-lineinfo>)
  target_link_libraries(voxcam_cuda_flags INTERFACE CUDA::cudart_static)
endif()
