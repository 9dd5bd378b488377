// The SSE2 build of TemplateMatcher's cross term: x86-64's baseline, so no extra flags and
// OpenCV's universal intrinsics stay in cv::hal_baseline (as lbp_sse2.cpp).
#if !defined(__SSE2__)
#error "correlation_sse2.cpp is for x86 targets with SSE2"
#endif

#define HANDTRACK_CORRELATION_NS sse2
#include "correlation_kernel.hpp"

namespace handtrack::simd
{

void cross_row_sse2(const std::uint32_t *image, std::size_t stride, const std::uint32_t *templ,
		    int pairs, int rows, int count, std::uint32_t *out)
{
	sse2::cross_row(image, stride, templ, pairs, rows, count, out);
}

} // namespace handtrack::simd
