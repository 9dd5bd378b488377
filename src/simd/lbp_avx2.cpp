// The AVX2 build of the LBP kernel (avx2_intrinsics.hpp says what the macros do).
#include "avx2_intrinsics.hpp"

#define HANDTRACK_LBP_NS avx2
#include "lbp_kernel.hpp"

namespace handtrack::simd
{

void lbp_row_avx2(const std::uint8_t *const *rows, std::uint8_t *out, int cols, int variant)
{
	avx2::lbp_row(rows, out, cols, variant);
}

} // namespace handtrack::simd
