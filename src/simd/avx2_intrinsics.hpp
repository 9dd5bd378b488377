// Included first by every src/simd/*_avx2.cpp, which CMakeLists.txt compiles with -mavx2
// and which are only called after isa_available(Isa::Avx2).
//
// Outside an OpenCV build, OpenCV's headers only detect SSE2 from the compiler, so the
// macros below tell them what these files may use: CV_AVX2 makes the universal intrinsics'
// v_uint8 a 256-bit vector, and CV_CPU_DISPATCH_MODE puts them in namespace cv::hal_AVX2
// instead of cv::hal_baseline. Without the latter, the AVX2-compiled copies of inline
// functions such as v_uint8x16::v_uint8x16 would share their mangled names with the
// baseline copies of other translation units, and the linker could keep the AVX2 one for
// everybody (an ODR violation that crashes CPUs without AVX2). The SSE levels are those
// -mavx2 implies; FMA and F16C are not (and not wanted), so CV_FMA3 and CV_FP16 stay unset.
#pragma once

#if !defined(__AVX2__)
#error "src/simd/*_avx2.cpp must be compiled with -mavx2"
#endif

#define CV_CPU_DISPATCH_MODE AVX2
#define CV_SSE3 1
#define CV_SSSE3 1
#define CV_SSE4_1 1
#define CV_SSE4_2 1
#define CV_AVX 1
#define CV_AVX2 1
#include <immintrin.h>
