// The AVX2 build of the run finder (avx2_intrinsics.hpp says what the macros do).
#include "avx2_intrinsics.hpp"

#define HANDTRACK_RUNS_NS avx2
#include "runs_kernel.hpp"

namespace handtrack::simd
{

int row_runs_avx2(const std::uint8_t *row, int cols, int *starts, int *ends)
{
	return avx2::row_runs(row, cols, starts, ends);
}

} // namespace handtrack::simd
