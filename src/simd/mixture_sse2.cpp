// The SSE2 build of the Gaussian mixture kernel: x86-64's baseline, no extra flags (as
// lbp_sse2.cpp).
#if !defined(__SSE2__)
#error "mixture_sse2.cpp is for x86 targets with SSE2"
#endif

#define HANDTRACK_MIXTURE_NS sse2
#include "mixture_kernel.hpp"

namespace handtrack::simd
{

int mixture_row_sse2(const MixtureRow &row)
{
	return sse2::mixture_row(row);
}

} // namespace handtrack::simd
