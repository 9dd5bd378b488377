// TemplateMatcher's cross term written once with OpenCV's universal intrinsics and
// compiled once per instruction set, as the LBP kernel is (lbp_kernel.hpp says why each
// ISA gets its own namespace and why nothing but the intrinsics may be used here): each
// src/simd/correlation_<isa>.cpp defines HANDTRACK_CORRELATION_NS and includes this file.
//
// The lanes are placements, not template pixels: lane k of a vector holds placement
// x0 + k, so a placement's sum never needs a horizontal add. Both sides come as pairs of
// pixels, two 16-bit halves of a 32-bit word (low half first):
// - the image's pair at x is (I[x], I[x + 1]), so the pairs of placements x0 .. x0 + L - 1
//   against template columns (2j, 2j + 1) are the L words from x0 + 2j, one plain load;
// - the template's pair j of a row is (T[2j], T[2j + 1]), broadcast to every lane.
// One 16-bit dot product (pmaddwd on x86, vmull/vmlal on NEON) then adds both products to
// each lane. Pixels are at most 255, so each product fits a signed 16 x 16 -> 32-bit
// multiply and a pair's sum (at most 130,050) a lane; the lane's running sum wraps modulo
// 2^32, which the caller keeps exact by giving it at most 66,051 template pixels
// (66,051 x 255^2 < 2^32).
#pragma once

#if !defined(HANDTRACK_CORRELATION_NS)
#error "define HANDTRACK_CORRELATION_NS (the ISA's namespace) before including correlation_kernel.hpp"
#endif

#include <opencv2/core/hal/intrin.hpp>

#include <cstddef>
#include <cstdint>

#if !CV_SIMD
#error "correlation_kernel.hpp needs OpenCV universal intrinsics (CV_SIMD) for this ISA"
#endif

namespace handtrack::simd::HANDTRACK_CORRELATION_NS
{

using cv::v_int16;
using cv::v_int32;

constexpr int kLanes = v_int32::nlanes;

// Blocks placements' sums over rows template rows: Block vectors share each broadcast.
template <int Block>
inline void placements(const std::uint32_t *image, std::size_t stride, const std::uint32_t *templ,
		       int pairs, int rows, std::uint32_t *out)
{
	v_int32 acc[Block];
	for (int b = 0; b < Block; ++b)
		acc[b] = cv::vx_setzero_s32();
	for (int y = 0; y < rows; ++y, image += stride, templ += pairs)
		for (int j = 0; j < pairs; ++j) {
			const v_int16 t = cv::v_reinterpret_as_s16(cv::vx_setall_u32(templ[j]));
			const std::uint32_t *p = image + 2 * j;
			for (int b = 0; b < Block; ++b)
				acc[b] = cv::v_dotprod(
					cv::v_reinterpret_as_s16(cv::vx_load(p + b * kLanes)), t,
					acc[b]);
		}
	for (int b = 0; b < Block; ++b)
		cv::v_store(out + b * kLanes, cv::v_reinterpret_as_u32(acc[b]));
}

// placements<vectors>, for vectors from 1 to Block (nothing for 0).
template <int Block>
inline void tail(int vectors, const std::uint32_t *image, std::size_t stride,
		 const std::uint32_t *templ, int pairs, int rows, std::uint32_t *out)
{
	if constexpr (Block > 0) {
		if (vectors == Block)
			placements<Block>(image, stride, templ, pairs, rows, out);
		else
			tail<Block - 1>(vectors, image, stride, templ, pairs, rows, out);
	}
}

// out[k] for k < count: the cross term of placement k against rows template rows of pairs
// pairs each (templ, row after row), image being the pair image at the placements' row
// (rows stride words apart). Reads and writes up to count rounded up to kLanes.
// Eight vectors of placements share each broadcast; the last few go as one block of as
// many as are left, since a lone vector per pass would cost a broadcast per multiply.
inline void cross_row(const std::uint32_t *image, std::size_t stride, const std::uint32_t *templ,
		      int pairs, int rows, int count, std::uint32_t *out)
{
	int k = 0;
	for (; count - k > 7 * kLanes; k += 8 * kLanes)
		placements<8>(image + k, stride, templ, pairs, rows, out + k);
	tail<7>((count - k + kLanes - 1) / kLanes, image + k, stride, templ, pairs, rows, out + k);
}

} // namespace handtrack::simd::HANDTRACK_CORRELATION_NS
