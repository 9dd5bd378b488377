// The run finder of the component labeller written once with OpenCV's
// universal intrinsics and compiled once per instruction set, exactly as the
// LBP kernel is (see lbp_kernel.hpp for why each ISA gets its own namespace and
// why nothing but the intrinsics may be used here): each src/simd/runs_<isa>.cpp
// defines HANDTRACK_RUNS_NS and includes this file.
//
// A run is a maximal stretch of nonzero bytes, [start, end) with end
// exclusive, listed left to right: the same list as the scalar finder in
// src/component_labeller.cpp, for every ISA.
//
// Per block of one vector the kernel takes the nonzero lanes as a bit mask
// (bit i = pixel x + i) and XORs it with itself shifted by one pixel, the bit
// shifted in being the last pixel of the previous block: what remains are the
// transitions, alternately a start and an end. Blocks that are all zero or all
// nonzero and continue the previous block's state have no transition and cost
// one compare; only mixed blocks walk their bits.
#pragma once

#if !defined(HANDTRACK_RUNS_NS)
#error "define HANDTRACK_RUNS_NS (the ISA's namespace) before including runs_kernel.hpp"
#endif

#include <opencv2/core/hal/intrin.hpp>

#include <cstdint>

#if !CV_SIMD
#error "runs_kernel.hpp needs OpenCV universal intrinsics (CV_SIMD) for this ISA"
#endif

namespace handtrack::simd::HANDTRACK_RUNS_NS
{

using cv::v_uint8;
using cv::vx_load;
using cv::vx_setzero_u8;

constexpr int kLanes = v_uint8::nlanes;
// v_signmask returns an int: one bit per lane must fit in it.
static_assert(kLanes <= 32, "the lane mask must fit 32 bits");

// Bit i set where row[i] is nonzero, for the kLanes pixels from row.
inline std::uint64_t nonzero_bits(const std::uint8_t *row)
{
	const v_uint8 zero = vx_load(row) == vx_setzero_u8();
	// The complement is taken on the integer: ~ on the vector would cost an
	// extra instruction on SSE2, which has no byte "not equal".
	const std::uint64_t all = (std::uint64_t{1} << kLanes) - 1;
	return ~static_cast<std::uint64_t>(static_cast<std::uint32_t>(v_signmask(zero))) & all;
}

// Records the transitions of the nbits pixels from x whose nonzero mask is
// bits; inside says whether a run is open at x - 1 and is updated.
inline void transitions(std::uint64_t bits, int nbits, int x, bool &inside, int *starts, int *ends,
			int &count)
{
	const std::uint64_t valid = (std::uint64_t{1} << nbits) - 1;
	std::uint64_t t = (bits ^ ((bits << 1) | (inside ? 1u : 0u))) & valid;
	while (t != 0) {
		const int i = __builtin_ctzll(t);
		if (inside)
			ends[count++] = x + i;
		else
			starts[count] = x + i;
		inside = !inside;
		t &= t - 1;
	}
}

// The runs of row[0, cols) into starts/ends (room for (cols + 1) / 2 each);
// returns how many.
inline int row_runs(const std::uint8_t *row, int cols, int *starts, int *ends)
{
	int count = 0;
	bool inside = false;
	int x = 0;
	for (; x <= cols - kLanes; x += kLanes)
		transitions(nonzero_bits(row + x), kLanes, x, inside, starts, ends, count);
	const int rest = cols - x;
	if (rest > 0) {
		std::uint64_t bits = 0;
		if (cols >= kLanes) {
			// The last vector ends at cols (it overlaps pixels already
			// seen): keep only its new pixels, which are its top bits.
			bits = nonzero_bits(row + cols - kLanes) >> (kLanes - rest);
		} else {
			for (int i = 0; i < rest; ++i)
				bits |= std::uint64_t{row[x + i] != 0} << i;
		}
		transitions(bits, rest, x, inside, starts, ends, count);
	}
	if (inside)
		ends[count++] = cols;
	cv::vx_cleanup();
	return count;
}

} // namespace handtrack::simd::HANDTRACK_RUNS_NS
