// The SSE2 build of the run finder: x86-64's baseline, so no extra flags and
// OpenCV's universal intrinsics stay in cv::hal_baseline (as lbp_sse2.cpp).
#if !defined(__SSE2__)
#error "runs_sse2.cpp is for x86 targets with SSE2"
#endif

#define HANDTRACK_RUNS_NS sse2
#include "runs_kernel.hpp"

namespace handtrack::simd
{

int row_runs_sse2(const std::uint8_t *row, int cols, int *starts, int *ends)
{
	return sse2::row_runs(row, cols, starts, ends);
}

} // namespace handtrack::simd
