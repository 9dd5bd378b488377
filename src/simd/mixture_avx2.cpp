// The AVX2 build of the Gaussian mixture kernel (avx2_intrinsics.hpp says what the macros
// do; CMakeLists.txt adds -ffp-contract=off: -mavx2 alone has no FMA, but no fusing is meant).
#include "avx2_intrinsics.hpp"

#define HANDTRACK_MIXTURE_NS avx2
#include "mixture_kernel.hpp"

namespace handtrack::simd
{

int mixture_row_avx2(const MixtureRow &row)
{
	return avx2::mixture_row(row);
}

} // namespace handtrack::simd
