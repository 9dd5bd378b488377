// The NEON build of the Gaussian mixture kernel (arm and aarch64 only; see lbp_neon.cpp
// for CV_CPU_DISPATCH_MODE). On 32-bit ARM it does no pixel (mixture_kernel.hpp says why).
#if !defined(__ARM_NEON) && !defined(__ARM_NEON__)
#error "mixture_neon.cpp must be compiled with NEON enabled"
#endif

#define CV_CPU_DISPATCH_MODE NEON

#define HANDTRACK_MIXTURE_NS neon
#include "mixture_kernel.hpp"

namespace handtrack::simd
{

int mixture_row_neon(const MixtureRow &row)
{
	return neon::mixture_row(row);
}

} // namespace handtrack::simd
