// The AVX2 build of the colour kernel (avx2_intrinsics.hpp says what the macros do).
#include "avx2_intrinsics.hpp"

#define HANDTRACK_COLOUR_NS avx2
#include "colour_kernel.hpp"

namespace handtrack::simd
{

void colour_row_avx2(const std::uint8_t *bgr, std::uint8_t *grey, std::uint16_t *bins, int cols,
		     const std::int32_t *sdiv, const std::int32_t *hdiv, int hue_bins, int sat_bins,
		     int min_value, int min_saturation)
{
	avx2::colour_row(bgr, grey, bins, cols, sdiv, hdiv, hue_bins, sat_bins, min_value,
			 min_saturation);
}

void back_project_row_avx2(const std::uint16_t *bins, const std::int32_t *table, int size,
			   std::uint8_t *prob, int cols)
{
	avx2::back_project_row(bins, table, size, prob, cols);
}

} // namespace handtrack::simd
