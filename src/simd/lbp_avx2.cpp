// The AVX2 build of the LBP kernel, compiled with -mavx2 (CMakeLists.txt) and
// only called after __builtin_cpu_supports("avx2") (src/lbp.cpp).
//
// Outside an OpenCV build, OpenCV's headers only detect SSE2 from the compiler,
// so the macros below tell them what this file may use: CV_AVX2 makes the
// universal intrinsics' v_uint8 a 256-bit vector, and CV_CPU_DISPATCH_MODE
// puts them in namespace cv::hal_AVX2 instead of cv::hal_baseline. Without the
// latter, the AVX2-compiled copies of inline functions such as
// v_uint8x16::v_uint8x16 would share their mangled names with the baseline
// copies of other translation units, and the linker could keep the AVX2 one
// for everybody (an ODR violation that crashes CPUs without AVX2).
// The SSE levels are those -mavx2 implies; FMA and F16C are not (and not
// wanted), so CV_FMA3 and CV_FP16 stay unset.
#if !defined(__AVX2__)
#error "lbp_avx2.cpp must be compiled with -mavx2"
#endif

#define CV_CPU_DISPATCH_MODE AVX2
#define CV_SSE3 1
#define CV_SSSE3 1
#define CV_SSE4_1 1
#define CV_SSE4_2 1
#define CV_AVX 1
#define CV_AVX2 1
#include <immintrin.h>

#define HANDTRACK_LBP_NS avx2
#include "lbp_kernel.hpp"

namespace handtrack::simd
{

void lbp_row_avx2(const std::uint8_t *const *rows, std::uint8_t *out, int cols, int variant)
{
	avx2::lbp_row(rows, out, cols, variant);
}

} // namespace handtrack::simd
