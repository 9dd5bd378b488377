// The AVX2 build of the factor-2 block mean (avx2_intrinsics.hpp says what the macros do).
#include "avx2_intrinsics.hpp"

#define HANDTRACK_HALVE_NS avx2
#include "halve_kernel.hpp"

namespace handtrack::simd
{

int halve_row_avx2(const unsigned char *top, const unsigned char *bottom, unsigned char *out,
		   int cols, int channels)
{
	return avx2::halve_row(top, bottom, out, cols, channels);
}

} // namespace handtrack::simd
