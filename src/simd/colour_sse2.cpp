// The SSE2 build of the colour kernel: x86-64's baseline, no extra flags (as
// lbp_sse2.cpp).
#if !defined(__SSE2__)
#error "colour_sse2.cpp is for x86 targets with SSE2"
#endif

#define HANDTRACK_COLOUR_NS sse2
#include "colour_kernel.hpp"

namespace handtrack::simd
{

void colour_row_sse2(const std::uint8_t *bgr, std::uint8_t *grey, std::uint16_t *bins, int cols,
		     const std::int32_t *sdiv, const std::int32_t *hdiv, int hue_bins, int sat_bins,
		     int min_value, int min_saturation)
{
	sse2::colour_row(bgr, grey, bins, cols, sdiv, hdiv, hue_bins, sat_bins, min_value,
			 min_saturation);
}

} // namespace handtrack::simd
