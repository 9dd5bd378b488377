// One stump of HaarCascade (src/haar_cascade.cpp) over four windows at a time with AArch64
// NEON: NEON has no gather, so each rectangle's corners are loaded lane by lane, then the
// rectangle sums in int32 and per lane the scalar code's IEEE operations in its order (int
// to float, weight times sum, the sums, times 1/sigma, the compare, float to double, the
// double add), so each lane's result is the scalar one bit for bit. Built with
// -ffp-contract=off: AArch64's default would fuse the multiply-adds, and the scalar loop's
// are not fused.
#include <arm_neon.h>

#include <cstddef>
#include <cstdint>

namespace handtrack::simd
{

namespace
{

// sum[base[i] + c] for the four lanes.
inline int32x4_t gather(const std::int32_t *sum, const int *base, int c)
{
	int32x4_t v = vdupq_n_s32(0);
	v = vld1q_lane_s32(sum + base[0] + c, v, 0);
	v = vld1q_lane_s32(sum + base[1] + c, v, 1);
	v = vld1q_lane_s32(sum + base[2] + c, v, 2);
	v = vld1q_lane_s32(sum + base[3] + c, v, 3);
	return v;
}

inline float32x4_t rect(const std::int32_t *sum, const int *base, const int *c)
{
	const int32x4_t a = gather(sum, base, c[0]), b = gather(sum, base, c[1]),
			d = gather(sum, base, c[2]), e = gather(sum, base, c[3]);
	return vcvtq_f32_s32(vaddq_s32(vsubq_s32(vsubq_s32(a, b), d), e));
}

} // namespace

std::size_t haar_stump_neon(const std::int32_t *sum, const int *offset, const float *norm,
			    double *t, std::size_t n, const int (*o)[4], const float *weight,
			    bool three, float threshold, float left, float right)
{
	const float32x4_t th = vdupq_n_f32(threshold), lv = vdupq_n_f32(left),
			  rv = vdupq_n_f32(right);
	std::size_t j = 0;
	for (; j + 4 <= n; j += 4) {
		const int *base = offset + j;
		float32x4_t v = vaddq_f32(vmulq_n_f32(rect(sum, base, o[0]), weight[0]),
					  vmulq_n_f32(rect(sum, base, o[1]), weight[1]));
		if (three)
			v = vaddq_f32(v, vmulq_n_f32(rect(sum, base, o[2]), weight[2]));
		v = vmulq_f32(v, vld1q_f32(norm + j));
		const float32x4_t pick = vbslq_f32(vcltq_f32(v, th), lv, rv);
		vst1q_f64(t + j, vaddq_f64(vld1q_f64(t + j), vcvt_f64_f32(vget_low_f32(pick))));
		vst1q_f64(t + j + 2, vaddq_f64(vld1q_f64(t + j + 2), vcvt_high_f64_f32(pick)));
	}
	return j;
}

} // namespace handtrack::simd
