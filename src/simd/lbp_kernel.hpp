// The LBP kernel written once with OpenCV's universal intrinsics and compiled
// once per instruction set: each src/simd/lbp_<isa>.cpp sets up the compiler
// flags and OpenCV macros for its ISA, defines HANDTRACK_LBP_NS and includes
// this file, so v_uint8 is that ISA's widest byte vector and every function
// below lands in handtrack::simd::<isa>. The distinct namespaces (here and
// OpenCV's cv::hal_<mode>) matter: the same inline functions compiled for
// different ISAs must never be merged by the linker (ODR), or a baseline
// caller could end up running AVX2 code.
//
// The arithmetic is the reference's (src/lbp.cpp), bit for bit:
// - OLBP and the ELBP axis points: bit p set when neighbour >= centre.
// - ELBP diagonals: S = 88 a + 62 b + 62 c + 44 d over the 2x2 cell (a the
//   pixel nearest the centre, d the farthest), in 16-bit lanes as
//   44 (2a + d) + 62 (b + c) <= 44 * 765 + 62 * 510 = 65280, so no step
//   overflows. S >= 256 g_c is tested as (S >> 8) >= g_c in byte lanes.
// - ULBP: the label is computed arithmetically instead of by a table lookup
//   (no byte shuffle exists in the universal intrinsics); see uniform_label().
//
// It is compiled with ISA flags, so it must use nothing but the intrinsics: no
// cv::Mat and no std:: function (std::min and friends), whose out-of-line
// copies would be shared with the baseline translation units. `nm -C` on the
// ISA objects lists only symbols in cv::hal_<mode> and handtrack::simd::<isa>,
// also at -O0.
#pragma once

#if !defined(HANDTRACK_LBP_NS)
#error "define HANDTRACK_LBP_NS (the ISA's namespace) before including lbp_kernel.hpp"
#endif

#include <opencv2/core/hal/intrin.hpp>

#include <cstddef>
#include <cstdint>

#if !CV_SIMD
#error "lbp_kernel.hpp needs OpenCV universal intrinsics (CV_SIMD) for this ISA"
#endif

namespace handtrack::simd::HANDTRACK_LBP_NS
{

using cv::v_int16;
using cv::v_int8;
using cv::v_uint16;
using cv::v_uint8;
using cv::vx_load;
using cv::vx_setall_s8;
using cv::vx_setall_u16;
using cv::vx_setall_u8;
using cv::vx_setzero_s8;
using cv::vx_setzero_u8;

// Values of LbpVariant (include/handtrack/lbp.hpp), passed as an int so that
// this ISA-compiled code does not depend on the public header.
enum Variant { kOriginal = 0, kExtended = 1, kUniform = 2 };

// Every kernel needs rows of at least this many pixels (lbp.cpp pads narrower
// images to it); 64 leaves room for 512-bit vectors.
constexpr int kMinCols = 64;
static_assert(v_uint8::nlanes <= kMinCols);

// The rows around the current one: at(dx, dy, x) loads the vector of pixels
// (x + dx .. x + dx + lanes - 1, y + dy). rows[r + dy] points at x = 0 of row
// y + dy, already clamped to the image by the caller.
template <int R> struct Window {
	const std::uint8_t *const *rows;

	v_uint8 at(int dx, int dy, int x) const { return vx_load(rows[R + dy] + x + dx); }
};

// 0xff in the lanes where n >= c. Unsigned byte compares are not native on
// SSE2; max(n, c) == n is two instructions everywhere.
inline v_uint8 at_least(const v_uint8 &n, const v_uint8 &c)
{
	return v_max(n, c) == n;
}

inline v_uint8 bit(const v_uint8 &mask, int p)
{
	return mask & vx_setall_u8(static_cast<std::uint8_t>(1 << p));
}

inline v_uint8 olbp(const Window<1> &w, int x)
{
	const v_uint8 c = w.at(0, 0, x);
	v_uint8 code = bit(at_least(w.at(1, 0, x), c), 0);
	code = code | bit(at_least(w.at(1, -1, x), c), 1);
	code = code | bit(at_least(w.at(0, -1, x), c), 2);
	code = code | bit(at_least(w.at(-1, -1, x), c), 3);
	code = code | bit(at_least(w.at(-1, 0, x), c), 4);
	code = code | bit(at_least(w.at(-1, 1, x), c), 5);
	code = code | bit(at_least(w.at(0, 1, x), c), 6);
	code = code | bit(at_least(w.at(1, 1, x), c), 7);
	return code;
}

// floor(S / 256) for the diagonal sample in direction (dx, dy).
inline v_uint8 diagonal(const Window<2> &w, int dx, int dy, int x)
{
	v_uint16 a0, a1, b0, b1, c0, c1, d0, d1;
	v_expand(w.at(dx, dy, x), a0, a1);
	v_expand(w.at(2 * dx, dy, x), b0, b1);
	v_expand(w.at(dx, 2 * dy, x), c0, c1);
	v_expand(w.at(2 * dx, 2 * dy, x), d0, d1);
	const v_uint16 w44 = vx_setall_u16(44), w62 = vx_setall_u16(62);
	const v_uint16 s0 = v_add_wrap(v_mul_wrap(v_add_wrap(v_add_wrap(a0, a0), d0), w44),
				       v_mul_wrap(v_add_wrap(b0, c0), w62));
	const v_uint16 s1 = v_add_wrap(v_mul_wrap(v_add_wrap(v_add_wrap(a1, a1), d1), w44),
				       v_mul_wrap(v_add_wrap(b1, c1), w62));
	// After the shift every lane is <= 255, so the signed saturating pack
	// (one instruction on SSE2) is exact.
	return v_pack_u(v_reinterpret_as_s16(v_shr<8>(s0)), v_reinterpret_as_s16(v_shr<8>(s1)));
}

inline v_uint8 elbp(const Window<2> &w, int x)
{
	const v_uint8 c = w.at(0, 0, x);
	v_uint8 code = bit(at_least(w.at(2, 0, x), c), 0);
	code = code | bit(at_least(diagonal(w, 1, -1, x), c), 1);
	code = code | bit(at_least(w.at(0, -2, x), c), 2);
	code = code | bit(at_least(diagonal(w, -1, -1, x), c), 3);
	code = code | bit(at_least(w.at(-2, 0, x), c), 4);
	code = code | bit(at_least(diagonal(w, -1, 1, x), c), 5);
	code = code | bit(at_least(w.at(0, 2, x), c), 6);
	code = code | bit(at_least(diagonal(w, 1, 1, x), c), 7);
	return code;
}

// The uniform table's label of each code, computed rather than looked up (the
// ULBP kernel tests compare it with the table on a frame that holds all 256
// ELBP codes). Counting the uniform codes below each one gives, with
// k = popcount(c):
// - bit 7 clear: c is 0 or a run of ones with top bit h, label T(h) + k;
// - bit 7 set: ~c is 0 or a run of ones with top bit h, label 49 + k - T(h);
// where T(h) = h (h + 1) / 2 (and T = 0 for ~c or c = 0). Both use
// m = c ^ (bit 7 ? 0xff : 0), whose top bit h gives
// T(h) = sum over j = 1..6 of j [m >= 2^j]. Non-uniform codes (more than two
// circular 0/1 transitions) get 58.
inline v_uint8 uniform_label(const v_uint8 &c)
{
	const v_uint8 one = vx_setall_u8(1);
	// 0xff where bit 7 is set: a signed compare, as bytes cannot be shifted.
	const v_uint8 top = v_reinterpret_as_u8(v_reinterpret_as_s8(c) < vx_setzero_s8());
	const v_uint8 rotated = v_add_wrap(c, c) | (top & one);
	// Uniform when the transitions c ^ rotl(c, 1) have at most two bits:
	// clearing the lowest set bit twice leaves zero.
	v_uint8 transitions = c ^ rotated;
	transitions = transitions & v_sub_wrap(transitions, one);
	transitions = transitions & v_sub_wrap(transitions, one);
	const v_uint8 uniform = transitions == vx_setzero_u8();

	const v_int8 m = v_reinterpret_as_s8(c ^ top);
	v_uint8 tri = vx_setzero_u8();
	for (int j = 1; j <= 6; ++j) {
		const v_int8 reached = m > vx_setall_s8(static_cast<std::int8_t>((1 << j) - 1));
		tri = v_add_wrap(tri, v_reinterpret_as_u8(reached) &
					      vx_setall_u8(static_cast<std::uint8_t>(j)));
	}
	// (tri ^ top) - top is tri, or -tri where bit 7 is set.
	v_uint8 label = v_add_wrap(v_popcount(c), v_sub_wrap(tri ^ top, top));
	label = v_add_wrap(label, top & vx_setall_u8(49));
	return v_select(uniform, label, vx_setall_u8(58));
}

template <int V> inline v_uint8 code(const Window<V == kOriginal ? 1 : 2> &w, int x)
{
	if constexpr (V == kOriginal)
		return olbp(w, x);
	else if constexpr (V == kExtended)
		return elbp(w, x);
	else
		return uniform_label(elbp(w, x));
}

template <int V> void row(const std::uint8_t *const *rows, std::uint8_t *out, int cols)
{
	constexpr int lanes = v_uint8::nlanes;
	const Window<V == kOriginal ? 1 : 2> w{rows};
	for (int x = 0; x < cols; x += lanes) {
		// The last vector is moved back to end at cols: it overlaps the
		// previous one and rewrites the same codes.
		const int xv = x <= cols - lanes ? x : cols - lanes;
		v_store(out + xv, code<V>(w, xv));
	}
}

// The codes of one row, columns [0, cols). rows holds 2r + 1 pointers (r = 1
// for OLBP, 2 otherwise) to x = 0 of the rows y - r .. y + r, each readable
// over [-r, cols + r); cols >= kMinCols. out must not overlap them.
inline void lbp_row(const std::uint8_t *const *rows, std::uint8_t *out, int cols, int variant)
{
	switch (variant) {
	case kOriginal:
		row<kOriginal>(rows, out, cols);
		break;
	case kExtended:
		row<kExtended>(rows, out, cols);
		break;
	default:
		row<kUniform>(rows, out, cols);
		break;
	}
	cv::vx_cleanup();
}

} // namespace handtrack::simd::HANDTRACK_LBP_NS
