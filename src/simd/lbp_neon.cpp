// The NEON build of the LBP kernel, compiled only for arm and aarch64
// (CMakeLists.txt; 32-bit arm gets -mfpu=neon). OpenCV's headers detect NEON
// from the compiler (__ARM_NEON); CV_CPU_DISPATCH_MODE puts the universal
// intrinsics in namespace cv::hal_NEON, so on 32-bit arm, where the other
// translation units are compiled without NEON, the NEON-compiled inline
// functions cannot be merged with theirs (ODR). On aarch64 NEON is baseline
// and the separate namespace is merely harmless.
#if !defined(__ARM_NEON) && !defined(__ARM_NEON__)
#error "lbp_neon.cpp must be compiled with NEON enabled"
#endif

#define CV_CPU_DISPATCH_MODE NEON

#define HANDTRACK_LBP_NS neon
#include "lbp_kernel.hpp"

namespace handtrack::simd
{

void lbp_row_neon(const std::uint8_t *const *rows, std::uint8_t *out, int cols, int variant)
{
	neon::lbp_row(rows, out, cols, variant);
}

} // namespace handtrack::simd
