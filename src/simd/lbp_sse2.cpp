// The SSE2 build of the LBP kernel: x86-64's baseline, so this file gets no
// extra flags and OpenCV's universal intrinsics pick 128-bit SSE2 vectors in
// their baseline namespace (cv::hal_baseline), like any other translation unit.
#if !defined(__SSE2__)
#error "lbp_sse2.cpp is for x86 targets with SSE2"
#endif

#define HANDTRACK_LBP_NS sse2
#include "lbp_kernel.hpp"

namespace handtrack::simd
{

void lbp_row_sse2(const std::uint8_t *const *rows, std::uint8_t *out, int cols, int variant)
{
	sse2::lbp_row(rows, out, cols, variant);
}

} // namespace handtrack::simd
