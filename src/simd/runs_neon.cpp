// The NEON build of the run finder, compiled only for arm and aarch64
// (CMakeLists.txt; 32-bit arm gets -mfpu=neon). CV_CPU_DISPATCH_MODE puts the
// universal intrinsics in cv::hal_NEON, as in lbp_neon.cpp, so that on 32-bit
// arm they cannot be merged with the baseline translation units' copies.
#if !defined(__ARM_NEON) && !defined(__ARM_NEON__)
#error "runs_neon.cpp must be compiled with NEON enabled"
#endif

#define CV_CPU_DISPATCH_MODE NEON

#define HANDTRACK_RUNS_NS neon
#include "runs_kernel.hpp"

namespace handtrack::simd
{

int row_runs_neon(const std::uint8_t *row, int cols, int *starts, int *ends)
{
	return neon::row_runs(row, cols, starts, ends);
}

} // namespace handtrack::simd
