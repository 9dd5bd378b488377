// HaarCascade's vector kernels (src/haar_cascade.cpp) with AArch64 NEON: the same contracts
// and the same groups of eight windows as src/simd/haar_avx2.cpp, here as two quads of four
// lanes, and the same bit-exact rule: per lane, the scalar code's single IEEE operations in
// its order (int to float, weight times sum, the sums, times 1/sigma, the compare, float to
// double, the double add), so each window's stage sum is the scalar one bit for bit. Built
// with -ffp-contract=off: GCC writes vmulq_f32 and vaddq_f32 as plain vector arithmetic,
// which it would otherwise fuse. AArch64 only: the gate's double square root and division
// have no vector form on 32-bit NEON.
//
// NEON has no gather. Windows next to each other along a row are loaded as a row's are (at
// step 2, vld2q keeps the even corners). For scattered ones, a stage's distinct corners
// (HaarCascade's shared form, where they are few enough) are read once per window with
// scalar loads into a list the rectangles read as vectors; otherwise each lane's rectangle
// sum is taken with scalar loads, and only the float and double work runs in vectors.
#include "handtrack/haar_cascade.hpp"

#include <arm_neon.h>

#include <cstddef>
#include <cstdint>

namespace handtrack::simd
{

namespace
{

struct Eight {
	int32x4_t lo, hi;
};

// The corners of eight windows at p, p + step, ... (step 1 or 2). At step 2, sixteen
// loaded and the even ones kept; the last load reads one past the eighth window's corner,
// and the integral image leaves room for it (as for AVX2).
inline Eight row_corners(const std::int32_t *p, int step)
{
	if (step == 1)
		return {vld1q_s32(p), vld1q_s32(p + 4)};
	return {vld2q_s32(p).val[0], vld2q_s32(p + 8).val[0]};
}

inline Eight rect_of(const Eight &a, const Eight &b, const Eight &d, const Eight &e)
{
	return {vaddq_s32(vsubq_s32(vsubq_s32(a.lo, b.lo), d.lo), e.lo),
		vaddq_s32(vsubq_s32(vsubq_s32(a.hi, b.hi), d.hi), e.hi)};
}

// rect(node, k): the sums of the node's rectangle k over the group's eight windows.
// Returns the lanes that pass, one bit each.
template <class Rect>
int stage_group(Rect rect, float32x4_t norm_lo, float32x4_t norm_hi, const HaarCascade::Node *node,
		int count, float threshold)
{
	float64x2_t t0 = vdupq_n_f64(0.0), t1 = t0, t2 = t0, t3 = t0;
	for (const HaarCascade::Node *end = node + count; node != end; ++node) {
		const Eight r0 = rect(*node, 0), r1 = rect(*node, 1);
		const float32x4_t w0 = vdupq_n_f32(node->weight[0]),
				  w1 = vdupq_n_f32(node->weight[1]);
		float32x4_t lo = vaddq_f32(vmulq_f32(w0, vcvtq_f32_s32(r0.lo)),
					   vmulq_f32(w1, vcvtq_f32_s32(r1.lo)));
		float32x4_t hi = vaddq_f32(vmulq_f32(w0, vcvtq_f32_s32(r0.hi)),
					   vmulq_f32(w1, vcvtq_f32_s32(r1.hi)));
		if (node->three) {
			const Eight r2 = rect(*node, 2);
			const float32x4_t w2 = vdupq_n_f32(node->weight[2]);
			lo = vaddq_f32(lo, vmulq_f32(w2, vcvtq_f32_s32(r2.lo)));
			hi = vaddq_f32(hi, vmulq_f32(w2, vcvtq_f32_s32(r2.hi)));
		}
		lo = vmulq_f32(lo, norm_lo);
		hi = vmulq_f32(hi, norm_hi);
		const float32x4_t th = vdupq_n_f32(node->threshold), left = vdupq_n_f32(node->left),
				  right = vdupq_n_f32(node->right);
		const float32x4_t pick_lo = vbslq_f32(vcltq_f32(lo, th), left, right);
		const float32x4_t pick_hi = vbslq_f32(vcltq_f32(hi, th), left, right);
		t0 = vaddq_f64(t0, vcvt_f64_f32(vget_low_f32(pick_lo)));
		t1 = vaddq_f64(t1, vcvt_high_f64_f32(pick_lo));
		t2 = vaddq_f64(t2, vcvt_f64_f32(vget_low_f32(pick_hi)));
		t3 = vaddq_f64(t3, vcvt_high_f64_f32(pick_hi));
	}
	// OpenCV's test: a stage sum below the threshold rejects.
	const float64x2_t th = vdupq_n_f64(double(threshold));
	const uint64x2_t r0 = vcltq_f64(t0, th), r1 = vcltq_f64(t1, th), r2 = vcltq_f64(t2, th),
			 r3 = vcltq_f64(t3, th);
	int bits = 0;
	bits |= vgetq_lane_u64(r0, 0) ? 0 : 1;
	bits |= vgetq_lane_u64(r0, 1) ? 0 : 2;
	bits |= vgetq_lane_u64(r1, 0) ? 0 : 4;
	bits |= vgetq_lane_u64(r1, 1) ? 0 : 8;
	bits |= vgetq_lane_u64(r2, 0) ? 0 : 16;
	bits |= vgetq_lane_u64(r2, 1) ? 0 : 32;
	bits |= vgetq_lane_u64(r3, 0) ? 0 : 64;
	bits |= vgetq_lane_u64(r3, 1) ? 0 : 128;
	return bits;
}

inline void store_pass(std::uint8_t *pass, int bits)
{
	for (int k = 0; k < 8; ++k)
		pass[k] = std::uint8_t((bits >> k) & 1);
}

inline int stage_row_group(const std::int32_t *p, int step, const float *norm,
			   const HaarCascade::Node *node, int count, float threshold)
{
	return stage_group(
		[&](const HaarCascade::Node &n, int k) {
			const int *c = n.o[k];
			return rect_of(row_corners(p + c[0], step), row_corners(p + c[1], step),
				       row_corners(p + c[2], step), row_corners(p + c[3], step));
		},
		vld1q_f32(norm), vld1q_f32(norm + 4), node, count, threshold);
}

} // namespace

std::size_t haar_stage_neon(const std::int32_t *sum, const int *offset, int step, const float *norm,
			    std::uint8_t *pass, std::size_t n, const HaarCascade::Node *node,
			    int count, float threshold, const int *shared, int shared_count)
{
	std::size_t j = 0;
	for (; j + 8 <= n; j += 8) {
		const int *at = offset + j;
		int bits;
		// Side by side along a row (offsets step apart: each gap is at least step, and
		// more from one row to the next): loaded as a row's are.
		if (at[7] - at[0] == 7 * step) {
			bits = stage_row_group(sum + at[0], step, norm + j, node, count, threshold);
		} else {
			const std::int32_t *w[8];
			for (int k = 0; k < 8; ++k)
				w[k] = sum + at[k];
			const float32x4_t norm_lo = vld1q_f32(norm + j),
					  norm_hi = vld1q_f32(norm + j + 4);
			if (shared) {
				// Each of the stage's distinct corners once per window, into a
				// list the rectangles then read as vectors.
				alignas(16) std::int32_t taken[HaarCascade::max_shared_corners][8];
				for (int i = 0; i < shared_count; ++i) {
					const int c = shared[i];
					for (int k = 0; k < 8; ++k)
						taken[i][k] = w[k][c];
				}
				// One two-register load per corner: its address is one add.
				auto corner = [&](int i) {
					const int32x4x2_t v = vld1q_s32_x2(taken[i]);
					return Eight{v.val[0], v.val[1]};
				};
				bits = stage_group(
					[&](const HaarCascade::Node &n, int k) {
						const std::uint16_t *c = n.c[k];
						return rect_of(corner(c[0]), corner(c[1]),
							       corner(c[2]), corner(c[3]));
					},
					norm_lo, norm_hi, node, count, threshold);
			} else {
				bits = stage_group(
					[&](const HaarCascade::Node &n, int k) {
						const int *c = n.o[k];
						std::int32_t r[8];
						for (int q = 0; q < 8; ++q) {
							const std::int32_t *p = w[q];
							r[q] = p[c[0]] - p[c[1]] - p[c[2]] +
							       p[c[3]];
						}
						return Eight{vld1q_s32(r), vld1q_s32(r + 4)};
					},
					norm_lo, norm_hi, node, count, threshold);
			}
		}
		store_pass(pass + j, bits);
	}
	return j;
}

std::size_t haar_stage_row_neon(const std::int32_t *row, int step, const float *norm,
				std::uint8_t *pass, std::size_t n, const HaarCascade::Node *node,
				int count, float threshold)
{
	std::size_t j = 0;
	for (; j + 8 <= n; j += 8)
		store_pass(pass + j, stage_row_group(row + std::size_t(step) * j, step, norm + j,
						     node, count, threshold));
	return j;
}

std::size_t haar_gate_row_neon(const std::int32_t *sum_row, const std::uint32_t *sq_row, int step,
			       const int *inner, double inner_area, std::size_t n, float *norm,
			       std::uint8_t *gate)
{
	const float64x2_t area = vdupq_n_f64(inner_area), one = vdupq_n_f64(1.0),
			  zero = vdupq_n_f64(0.0), limit = vdupq_n_f64(1e-1);
	std::size_t j = 0;
	for (; j + 8 <= n; j += 8) {
		const std::size_t at = std::size_t(step) * j;
		const std::int32_t *sp = sum_row + at;
		const std::int32_t *qp = reinterpret_cast<const std::int32_t *>(sq_row) + at;
		const Eight s =
			rect_of(row_corners(sp + inner[0], step), row_corners(sp + inner[1], step),
				row_corners(sp + inner[2], step), row_corners(sp + inner[3], step));
		const Eight q =
			rect_of(row_corners(qp + inner[0], step), row_corners(qp + inner[1], step),
				row_corners(qp + inner[2], step), row_corners(qp + inner[3], step));
		int bits = 0;
		// Two windows per double pair: the sums to double exactly (the squares'
		// difference is unsigned), then the scalar's double expression.
		const int32x2_t sh[4] = {vget_low_s32(s.lo), vget_high_s32(s.lo),
					 vget_low_s32(s.hi), vget_high_s32(s.hi)};
		const uint32x2_t qh[4] = {vget_low_u32(vreinterpretq_u32_s32(q.lo)),
					  vget_high_u32(vreinterpretq_u32_s32(q.lo)),
					  vget_low_u32(vreinterpretq_u32_s32(q.hi)),
					  vget_high_u32(vreinterpretq_u32_s32(q.hi))};
		float32x2_t nv[4];
		for (int h = 0; h < 4; ++h) {
			const float64x2_t ds = vcvtq_f64_s64(vmovl_s32(sh[h]));
			const float64x2_t dq = vcvtq_f64_u64(vmovl_u32(qh[h]));
			const float64x2_t nf = vsubq_f64(vmulq_f64(area, dq), vmulq_f64(ds, ds));
			const uint64x2_t positive = vcgtq_f64(nf, zero);
			nv[h] = vcvt_f32_f64(
				vdivq_f64(one, vsqrtq_f64(vbslq_f64(positive, nf, one))));
			const uint64x2_t small =
				vcltq_f64(vmulq_f64(area, vcvt_f64_f32(nv[h])), limit);
			const uint64x2_t in = vandq_u64(positive, small);
			bits |= (vgetq_lane_u64(in, 0) ? 1 : 0) << (2 * h);
			bits |= (vgetq_lane_u64(in, 1) ? 1 : 0) << (2 * h + 1);
		}
		vst1q_f32(norm + j, vcombine_f32(nv[0], nv[1]));
		vst1q_f32(norm + j + 4, vcombine_f32(nv[2], nv[3]));
		store_pass(gate + j, bits);
	}
	return j;
}

void haar_integral_row_neon(const std::uint8_t *p, int w, const std::int32_t *sum_above,
			    const std::uint32_t *sq_above, std::int32_t *sum_row,
			    std::uint32_t *sq_row)
{
	// Running sums modulo 2^32, four at a time: each quad's prefix by two shifted adds,
	// plus the carry from the quad before; the same values as the scalar loop's.
	sum_row[0] = 0;
	sq_row[0] = 0;
	const uint32x4_t zero = vdupq_n_u32(0);
	uint32x4_t carry_s = zero, carry_q = zero;
	auto prefix = [&](uint32x4_t v) {
		v = vaddq_u32(v, vextq_u32(zero, v, 3));
		return vaddq_u32(v, vextq_u32(zero, v, 2));
	};
	int x = 0;
	for (; x + 16 <= w; x += 16) {
		const uint8x16_t px = vld1q_u8(p + x);
		const uint16x8_t lo8 = vmovl_u8(vget_low_u8(px)), hi8 = vmovl_u8(vget_high_u8(px));
		const uint16x8_t lo8q = vmulq_u16(lo8, lo8), hi8q = vmulq_u16(hi8, hi8);
		const uint32x4_t v[4] = {
			vmovl_u16(vget_low_u16(lo8)), vmovl_u16(vget_high_u16(lo8)),
			vmovl_u16(vget_low_u16(hi8)), vmovl_u16(vget_high_u16(hi8))};
		const uint32x4_t s2[4] = {
			vmovl_u16(vget_low_u16(lo8q)), vmovl_u16(vget_high_u16(lo8q)),
			vmovl_u16(vget_low_u16(hi8q)), vmovl_u16(vget_high_u16(hi8q))};
		for (int k = 0; k < 4; ++k) {
			const int at = x + 4 * k + 1;
			const uint32x4_t rs = vaddq_u32(prefix(v[k]), carry_s);
			const uint32x4_t rq = vaddq_u32(prefix(s2[k]), carry_q);
			carry_s = vdupq_laneq_u32(rs, 3);
			carry_q = vdupq_laneq_u32(rq, 3);
			vst1q_s32(sum_row + at,
				  vreinterpretq_s32_u32(vaddq_u32(
					  vreinterpretq_u32_s32(vld1q_s32(sum_above + at)), rs)));
			vst1q_u32(sq_row + at, vaddq_u32(vld1q_u32(sq_above + at), rq));
		}
	}
	std::uint32_t rs = vgetq_lane_u32(carry_s, 0), rq = vgetq_lane_u32(carry_q, 0);
	for (; x < w; ++x) {
		const std::uint32_t v = p[x];
		rs += v;
		rq += v * v;
		sum_row[x + 1] = std::int32_t(std::uint32_t(sum_above[x + 1]) + rs);
		sq_row[x + 1] = sq_above[x + 1] + rq;
	}
}

int haar_resize_row_neon(const std::uint8_t *s, int sw, int x, int end, const int *xo,
			 const int *xc, std::uint16_t *r)
{
	// As the AVX2 kernel: eight outputs whose pixel pairs lie within 16 bytes of the first,
	// one load and a table lookup (vqtbl1q) put each output's pair side by side; then
	// (256 - c1) p0 + c1 p1 in 32 bits, at most 256 * 255. Wider groups stop the loop.
	for (; x + 8 <= end; x += 8) {
		const int base = xo[x];
		if (xo[x + 7] + 1 - base > 15 || base + 16 > sw)
			break;
		const int32x4_t b = vdupq_n_s32(base);
		const uint32x4_t d0 = vreinterpretq_u32_s32(vsubq_s32(vld1q_s32(xo + x), b)),
				 d1 = vreinterpretq_u32_s32(vsubq_s32(vld1q_s32(xo + x + 4), b));
		const uint8x8_t d8 = vmovn_u16(vcombine_u16(vmovn_u32(d0), vmovn_u32(d1)));
		const uint8x8x2_t z = vzip_u8(d8, vadd_u8(d8, vdup_n_u8(1)));
		const uint16x8_t pairs = vreinterpretq_u16_u8(
			vqtbl1q_u8(vld1q_u8(s + base), vcombine_u8(z.val[0], z.val[1])));
		// Little-endian: p0 the low byte of each lane, p1 the high.
		const uint16x8_t p0 = vandq_u16(pairs, vdupq_n_u16(0xff)),
				 p1 = vshrq_n_u16(pairs, 8);
		const uint16x8_t c1 =
			vcombine_u16(vmovn_u32(vreinterpretq_u32_s32(vld1q_s32(xc + x))),
				     vmovn_u32(vreinterpretq_u32_s32(vld1q_s32(xc + x + 4))));
		const uint16x8_t c0 = vsubq_u16(vdupq_n_u16(256), c1);
		const uint32x4_t lo = vmlal_u16(vmull_u16(vget_low_u16(c0), vget_low_u16(p0)),
						vget_low_u16(c1), vget_low_u16(p1));
		const uint32x4_t hi = vmlal_high_u16(vmull_high_u16(c0, p0), c1, p1);
		vst1q_u16(r + x, vcombine_u16(vmovn_u32(lo), vmovn_u32(hi)));
	}
	return x;
}

} // namespace handtrack::simd
