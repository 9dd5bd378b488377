// The NEON build of the colour kernel (arm and aarch64 only; see lbp_neon.cpp
// for CV_CPU_DISPATCH_MODE).
#if !defined(__ARM_NEON) && !defined(__ARM_NEON__)
#error "colour_neon.cpp must be compiled with NEON enabled"
#endif

#define CV_CPU_DISPATCH_MODE NEON

#define HANDTRACK_COLOUR_NS neon
#include "colour_kernel.hpp"

namespace handtrack::simd
{

void colour_row_neon(const std::uint8_t *bgr, std::uint8_t *grey, std::uint16_t *bins, int cols,
		     const std::int32_t *sdiv, const std::int32_t *hdiv, int hue_bins, int sat_bins,
		     int min_value, int min_saturation)
{
	neon::colour_row(bgr, grey, bins, cols, sdiv, hdiv, hue_bins, sat_bins, min_value,
			 min_saturation);
}

} // namespace handtrack::simd
