// The NEON build of TemplateMatcher's cross term, compiled only for arm and aarch64
// (CMakeLists.txt; 32-bit arm gets -mfpu=neon). CV_CPU_DISPATCH_MODE puts the universal
// intrinsics in cv::hal_NEON, as in lbp_neon.cpp.
#if !defined(__ARM_NEON) && !defined(__ARM_NEON__)
#error "correlation_neon.cpp must be compiled with NEON enabled"
#endif

#define CV_CPU_DISPATCH_MODE NEON

#define HANDTRACK_CORRELATION_NS neon
#include "correlation_kernel.hpp"

namespace handtrack::simd
{

void cross_row_neon(const std::uint32_t *image, std::size_t stride, const std::uint32_t *templ,
		    int pairs, int rows, int count, std::uint32_t *out)
{
	neon::cross_row(image, stride, templ, pairs, rows, count, out);
}

} // namespace handtrack::simd
