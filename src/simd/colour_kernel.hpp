// The colour kernels (grey + HSV bins of one BGR row; the back-projection of a
// row of bins) written once with OpenCV's universal intrinsics and compiled
// once per instruction set, as the LBP kernel is (lbp_kernel.hpp says why each
// ISA gets its own namespace and why this file may use nothing but the
// intrinsics): each src/simd/colour_<isa>.cpp sets up its ISA, defines
// HANDTRACK_COLOUR_NS and includes this file.
//
// The arithmetic is the reference's (src/colour_bins.cpp), which is OpenCV
// 4.6's own fixed point, bit for bit:
// - grey = (3735 B + 19235 G + 9798 R + 2^14) >> 15, as two pmaddwd-style dot
//   products of (B, G) and (R, 1) pairs with (3735, 19235) and (9798, 2^14)
//   (every weight fits a signed 16-bit lane, the sum is below 2^23);
// - V = max, diff = V - min and the hue numerator (G - B, B - R + 2 diff or
//   R - G + 4 diff) in 16-bit lanes;
// - S = (diff sdiv[V] + 2^11) >> 12 and H = (num hdiv[diff] + 2^11) >> 12,
//   + 180 when negative, in 32-bit float lanes; the table entries are
//   computed by a division, not looked up (hue_saturation() proves both
//   exact);
// - bins in 16-bit lanes: hb = min(hue_bins - 1, floor(H hue_bins / 180)) with
//   the division as a high multiply (kDiv180), sb = (S sat_bins) >> 8
//   (S sat_bins <= 65280), bin = hb sat_bins + sb <= 46079, and 0xffff where
//   V < min_value or S < min_saturation.
#pragma once

#if !defined(HANDTRACK_COLOUR_NS)
#error "define HANDTRACK_COLOUR_NS (the ISA's namespace) before including colour_kernel.hpp"
#endif

#include <opencv2/core/hal/intrin.hpp>

#include <cstdint>

#if !CV_SIMD
#error "colour_kernel.hpp needs OpenCV universal intrinsics (CV_SIMD) for this ISA"
#endif

// Whether v_float32 division is IEEE's correctly rounded one, which
// hue_saturation() relies on: everywhere but 32-bit ARM, where OpenCV divides
// by a refined reciprocal estimate. There the tables are looked up instead.
#if CV_NEON && !CV_SIMD128_64F
#define HANDTRACK_COLOUR_IEEE_DIVISION 0
#else
#define HANDTRACK_COLOUR_IEEE_DIVISION 1
#endif

namespace handtrack::simd::HANDTRACK_COLOUR_NS
{

using cv::v_float32;
using cv::v_int16;
using cv::v_int32;
using cv::v_uint16;
using cv::v_uint32;
using cv::v_uint8;

// Rows narrower than this are padded by the caller (colour_bins.cpp); 64
// leaves room for 512-bit vectors.
constexpr int kMinCols = 64;
static_assert(v_uint8::nlanes <= kMinCols);

// OpenCV 4.6's BGR2GRAY weights for 8-bit input, Q15 (see colour_bins.cpp).
constexpr int kGreyB = 3735, kGreyG = 19235, kGreyR = 9798;
static_assert(kGreyB + kGreyG + kGreyR == 1 << 15);

// The numerators of OpenCV's tables: sdiv[x] = round(kSdiv / x), hdiv[x] =
// round(kHdiv / x) ((180 << 12) / (6 x) in OpenCV, the same real number).
constexpr int kSdiv = 255 << 12, kHdiv = (180 << 12) / 6;
static_assert(kHdiv * 6 == 180 << 12);

// floor(x / 180) == (x * kDiv180) >> 23 for 0 <= x <= 179 * 180 = 32220, the
// largest H hue_bins: kDiv180 = ceil(2^23 / 180) exceeds 2^23 / 180 by
// e = 0.622, so the product overshoots x / 180 by x e / 2^23 <= 0.0024, less
// than the 1/180 that separates x / 180 from the next integer above. The
// tests run every hue_bins 1..180 on every (H, S) pair.
constexpr int kDiv180 = 46604;
static_assert(kDiv180 == (1 << 23) / 180 + 1);

// The per-call constants, broadcast once per row.
struct Binning {
	v_uint16 hue_bins, sat_bins, hue_last, div180;
	v_int16 value_below, saturation_below; // min - 1: > is native
	const std::int32_t *sdiv, *hdiv;       // OpenCV's tables, 256 entries
};

// grey of 16-bit lanes b, g, r (each <= 255).
inline v_int16 grey_of(const v_int16 &b, const v_int16 &g, const v_int16 &r)
{
	// Little-endian pairs: the low 16 bits weigh the even lane.
	const v_int16 wbg = cv::v_reinterpret_as_s16(cv::vx_setall_s32((kGreyG << 16) | kGreyB));
	const v_int16 wr1 = cv::v_reinterpret_as_s16(cv::vx_setall_s32((1 << 30) | kGreyR));
	const v_int16 one = cv::vx_setall_s16(1);
	v_int16 bg0, bg1, r0, r1;
	cv::v_zip(b, g, bg0, bg1);
	cv::v_zip(r, one, r0, r1);
	const v_int32 y0 = cv::v_shr<15>(cv::v_dotprod(bg0, wbg) + cv::v_dotprod(r0, wr1));
	const v_int32 y1 = cv::v_shr<15>(cv::v_dotprod(bg1, wbg) + cv::v_dotprod(r1, wr1));
	return cv::v_pack(y0, y1);
}

#if HANDTRACK_COLOUR_IEEE_DIVISION
// x rounded to the nearest integer, for 0 <= x < 2^22: adding 2^23 leaves no
// fraction bit, so the sum is rounded (the project builds without
// -ffast-math, which could fold the two operations away).
inline v_float32 rounded(const v_float32 &x)
{
	const v_float32 magic = cv::vx_setall_f32(8388608.0f);
	return (x + magic) - magic;
}

// H and S of 32-bit lanes v, diff and the hue numerator num, exactly as
// OpenCV's integers, in float:
// 1. The table entry T = round(c / x) (c = kSdiv or kHdiv, x = V or diff in
//    1..255; x = 0, whose entry is 0, is taken as 1, as its entry only ever
//    multiplies 0: diff = 0 when V = 0, num = 0 when diff = 0). c / x is
//    never a half-integer (that needs (2k + 1) x = 2c = 2^13 * 255 or
//    2^14 * 15, so 2^13 | x) and lies at least |2c - (2k + 1) x| / (2x) >=
//    1 / (2x) from every half-integer; the float quotient q is within
//    2^-24 c / x < 2^-4 / x of it (c and x are exact), so rounded(q) = T,
//    whatever the tie rule (OpenCV rounds its double quotient, on the same
//    side).
// 2. S = floor(p + 1/2), p = diff T / 2^12: p < 255.04 (diff <= V and
//    T <= c / V + 1/2), so the float product of diff / 2^12 (exact) and T
//    is within 2^-17 of p, and adding 1/2 adds at most 2^-17 more. p + 1/2
//    is a multiple of 2^-12: when it is an integer, p = k - 1/2 is a float
//    and both steps are exact; otherwise it is at least 2^-12 > 2^-16 from
//    the integers around it, and truncating the sum floors it correctly.
// 3. H likewise, p = num T / 2^12 in [-30.2, 150.2]; where p + 1/2 < 0 (the
//    sign cannot flip: 0 itself is exact), 180 is added before truncating,
//    2^-17 more error at most, which is OpenCV's floor, then + 180.
// The tests compare every ISA with the reference on all 2^24 colours. Per
// 320x240 frame this is faster on SSE2 than gathering the tables (160 against
// 204 us) or multiplying the integers (180 us: SSE2 has no 32-bit multiply),
// and as fast on AVX2 (76 to 78 us all three).
inline void hue_saturation(const v_int32 &v, const v_int32 &diff, const v_int32 &num,
			   const Binning &, v_int32 &h, v_int32 &s)
{
	const v_float32 one = cv::vx_setall_f32(1.0f), half = cv::vx_setall_f32(0.5f);
	const v_float32 fd = cv::v_cvt_f32(diff);
	const v_float32 sdiv =
		rounded(cv::vx_setall_f32(float(kSdiv)) / cv::v_max(cv::v_cvt_f32(v), one));
	const v_float32 hdiv = rounded(cv::vx_setall_f32(float(kHdiv)) / cv::v_max(fd, one));
	const v_float32 q12 = cv::vx_setall_f32(1.0f / 4096);
	s = cv::v_trunc(sdiv * (fd * q12) + half);
	v_float32 hf = hdiv * (cv::v_cvt_f32(num) * q12) + half;
	const v_float32 wrap =
		cv::v_reinterpret_as_f32(cv::v_reinterpret_as_s32(hf < cv::vx_setzero_f32()) &
					 cv::v_reinterpret_as_s32(cv::vx_setall_f32(180.0f)));
	h = cv::v_trunc(hf + wrap);
}
#else
// OpenCV's fixed point as integers, with its tables: (x + 2^11) >> 12.
inline v_int32 descale(const v_int32 &x)
{
	return cv::v_shr<12>(x + cv::vx_setall_s32(1 << 11));
}

// H and S of 32-bit lanes v, diff and the hue numerator num, the tables
// looked up; every product is below 2^31 (diff sdiv <= 255 * 2^20,
// |num| hdiv <= 1275 * 122880).
inline void hue_saturation(const v_int32 &v, const v_int32 &diff, const v_int32 &num,
			   const Binning &k, v_int32 &h, v_int32 &s)
{
	s = descale(diff * cv::v_lut(k.sdiv, v));
	h = descale(num * cv::v_lut(k.hdiv, diff));
	h = h + (cv::v_reinterpret_as_s32(h < cv::vx_setzero_s32()) & cv::vx_setall_s32(180));
}
#endif

// The bins of 16-bit lanes b, g, r (each <= 255).
inline v_uint16 bins_of(const v_int16 &b, const v_int16 &g, const v_int16 &r, const Binning &k)
{
	const v_int16 v = cv::v_max(cv::v_max(b, g), r);
	const v_int16 diff = v - cv::v_min(cv::v_min(b, g), r);
	// OpenCV's precedence: V == R first, then V == G, else B.
	const v_int16 two_diff = diff + diff;
	const v_int16 num = cv::v_select(
		v == r, g - b, cv::v_select(v == g, b - r + two_diff, r - g + two_diff + two_diff));
	v_int32 v0, v1, d0, d1, n0, n1, h0, h1, s0, s1;
	cv::v_expand(v, v0, v1);
	cv::v_expand(diff, d0, d1);
	cv::v_expand(num, n0, n1);
	hue_saturation(v0, d0, n0, k, h0, s0);
	hue_saturation(v1, d1, n1, k, h1, s1);
	const v_int16 h = cv::v_pack(h0, h1), s = cv::v_pack(s0, s1);

	const v_uint16 hx = cv::v_mul_wrap(cv::v_reinterpret_as_u16(h), k.hue_bins);
	const v_uint16 hb = cv::v_min(cv::v_shr<7>(cv::v_mul_hi(hx, k.div180)), k.hue_last);
	const v_uint16 sb = cv::v_shr<8>(cv::v_mul_wrap(cv::v_reinterpret_as_u16(s), k.sat_bins));
	const v_uint16 bin = cv::v_add_wrap(cv::v_mul_wrap(hb, k.sat_bins), sb);
	const v_int16 pass = (v > k.value_below) & (s > k.saturation_below);
	return bin | ~cv::v_reinterpret_as_u16(pass);
}

inline void step(const std::uint8_t *bgr, std::uint8_t *grey, std::uint16_t *bins, const Binning &k)
{
	v_uint8 b8, g8, r8;
	cv::v_load_deinterleave(bgr, b8, g8, r8);
	v_uint16 b0, b1, g0, g1, r0, r1;
	cv::v_expand(b8, b0, b1);
	cv::v_expand(g8, g0, g1);
	cv::v_expand(r8, r0, r1);
	const v_int16 sb0 = cv::v_reinterpret_as_s16(b0), sb1 = cv::v_reinterpret_as_s16(b1);
	const v_int16 sg0 = cv::v_reinterpret_as_s16(g0), sg1 = cv::v_reinterpret_as_s16(g1);
	const v_int16 sr0 = cv::v_reinterpret_as_s16(r0), sr1 = cv::v_reinterpret_as_s16(r1);
	cv::v_store(grey, cv::v_pack_u(grey_of(sb0, sg0, sr0), grey_of(sb1, sg1, sr1)));
	cv::v_store(bins, bins_of(sb0, sg0, sr0, k));
	cv::v_store(bins + v_uint16::nlanes, bins_of(sb1, sg1, sr1, k));
}

// Grey and bins of one row of cols >= kMinCols BGR pixels. sdiv and hdiv are
// OpenCV's 256-entry tables (used where division is not IEEE); the outputs
// must not overlap bgr.
inline void colour_row(const std::uint8_t *bgr, std::uint8_t *grey, std::uint16_t *bins, int cols,
		       const std::int32_t *sdiv, const std::int32_t *hdiv, int hue_bins,
		       int sat_bins, int min_value, int min_saturation)
{
	const Binning k{cv::vx_setall_u16(static_cast<std::uint16_t>(hue_bins)),
			cv::vx_setall_u16(static_cast<std::uint16_t>(sat_bins)),
			cv::vx_setall_u16(static_cast<std::uint16_t>(hue_bins - 1)),
			cv::vx_setall_u16(static_cast<std::uint16_t>(kDiv180)),
			cv::vx_setall_s16(static_cast<std::int16_t>(min_value - 1)),
			cv::vx_setall_s16(static_cast<std::int16_t>(min_saturation - 1)),
			sdiv,
			hdiv};
	constexpr int lanes = v_uint8::nlanes;
	for (int x = 0; x < cols; x += lanes) {
		// The last vector is moved back to end at cols: it rewrites the
		// same values over the previous one.
		const int xv = x <= cols - lanes ? x : cols - lanes;
		step(bgr + 3 * xv, grey + xv, bins + xv, k);
	}
	cv::vx_cleanup();
}

// prob[x] = table[min(bins[x], size)] for one row of cols >= v_uint8::nlanes
// pixels; table holds size + 1 entries, the last 0 (gated and out-of-range
// bins). Only worth it where v_lut is a hardware gather: with AVX2 a real
// 320x240 frame takes 16 us against the scalar loop's 25; SSE2's lane-by-lane
// loads were slower than the loop (31 against 27 us on random bins). So only
// colour_avx2.cpp exports it.
inline void back_project_row(const std::uint16_t *bins, const std::int32_t *table, int size,
			     std::uint8_t *prob, int cols)
{
	constexpr int lanes = v_uint8::nlanes, half = v_uint16::nlanes;
	const v_uint16 last = cv::vx_setall_u16(static_cast<std::uint16_t>(size));
	for (int x = 0; x < cols; x += lanes) {
		const int xv = x <= cols - lanes ? x : cols - lanes;
		const v_uint16 lo = cv::v_min(cv::vx_load(bins + xv), last);
		const v_uint16 hi = cv::v_min(cv::vx_load(bins + xv + half), last);
		v_uint32 i0, i1, i2, i3;
		cv::v_expand(lo, i0, i1);
		cv::v_expand(hi, i2, i3);
		const v_int32 p0 = cv::v_lut(table, cv::v_reinterpret_as_s32(i0));
		const v_int32 p1 = cv::v_lut(table, cv::v_reinterpret_as_s32(i1));
		const v_int32 p2 = cv::v_lut(table, cv::v_reinterpret_as_s32(i2));
		const v_int32 p3 = cv::v_lut(table, cv::v_reinterpret_as_s32(i3));
		cv::v_store(prob + xv, cv::v_pack_u(cv::v_pack(p0, p1), cv::v_pack(p2, p3)));
	}
	cv::vx_cleanup();
}

} // namespace handtrack::simd::HANDTRACK_COLOUR_NS
