// The AVX2 build of TemplateMatcher's cross term (avx2_intrinsics.hpp says what the macros
// do).
#include "avx2_intrinsics.hpp"

#define HANDTRACK_CORRELATION_NS avx2
#include "correlation_kernel.hpp"

namespace handtrack::simd
{

void cross_row_avx2(const std::uint32_t *image, std::size_t stride, const std::uint32_t *templ,
		    int pairs, int rows, int count, std::uint32_t *out)
{
	avx2::cross_row(image, stride, templ, pairs, rows, count, out);
}

} // namespace handtrack::simd
