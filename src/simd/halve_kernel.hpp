// The 2 by 2 block mean of one row pair (downscale.cpp's factor 2), written once with
// OpenCV's universal intrinsics: src/downscale.cpp builds it for the baseline (SSE2, NEON on
// AArch64), src/simd/halve_avx2.cpp for AVX2, each after defining HANDTRACK_HALVE_NS (the
// ISA's namespace, as lbp_kernel.hpp explains).
//
// Exactly the scalar (sum + 2) >> 2: a pixel pair read as one 16-bit lane gives the even
// pixel in its low byte and the odd one in its high byte, so the pair sums need no shuffle;
// colour rows are split into their channels first.
#pragma once

#if !defined(HANDTRACK_HALVE_NS)
#error "define HANDTRACK_HALVE_NS (the ISA's namespace) before including halve_kernel.hpp"
#endif

#include <opencv2/core/hal/intrin.hpp>

#if !CV_SIMD
#error "halve_kernel.hpp needs OpenCV universal intrinsics (CV_SIMD) for this ISA"
#endif

namespace handtrack::simd::HANDTRACK_HALVE_NS
{

// Output columns [0, returned) of the row below top and bottom (cols outputs of channels 1
// or 3); the caller does the rest.
inline int halve_row(const unsigned char *top, const unsigned char *bottom, unsigned char *out,
		     int cols, int channels)
{
	using namespace cv;
	constexpr int lanes = v_uint8::nlanes; // outputs per channel per step
	const v_uint16 low = vx_setall_u16(0xff), two = vx_setall_u16(2);
	// The four pixels of lanes / 2 output values from two vectors of pixel pairs a row.
	auto half = [&](const v_uint8 &a, const v_uint8 &b) {
		const v_uint16 p = v_reinterpret_as_u16(a), q = v_reinterpret_as_u16(b);
		const v_uint16 sum = (p & low) + (p >> 8) + (q & low) + (q >> 8);
		return (sum + two) >> 2;
	};
	auto means = [&](const v_uint8 &a0, const v_uint8 &a1, const v_uint8 &b0,
			 const v_uint8 &b1) { return v_pack(half(a0, b0), half(a1, b1)); };
	int x = 0;
	if (channels == 1) {
		for (; x <= cols - lanes; x += lanes) {
			const unsigned char *t = top + 2 * x, *b = bottom + 2 * x;
			v_store(out + x, means(vx_load(t), vx_load(t + lanes), vx_load(b),
					       vx_load(b + lanes)));
		}
	} else {
		for (; x <= cols - lanes; x += lanes) {
			const unsigned char *t = top + 6 * x, *b = bottom + 6 * x;
			v_uint8 tb0, tg0, tr0, tb1, tg1, tr1, bb0, bg0, br0, bb1, bg1, br1;
			v_load_deinterleave(t, tb0, tg0, tr0);
			v_load_deinterleave(t + 3 * lanes, tb1, tg1, tr1);
			v_load_deinterleave(b, bb0, bg0, br0);
			v_load_deinterleave(b + 3 * lanes, bb1, bg1, br1);
			v_store_interleave(out + 3 * x, means(tb0, tb1, bb0, bb1),
					   means(tg0, tg1, bg0, bg1), means(tr0, tr1, br0, br1));
		}
	}
	vx_cleanup();
	return x;
}

} // namespace handtrack::simd::HANDTRACK_HALVE_NS
