// One stump of HaarCascade (src/haar_cascade.cpp) over eight windows at a time with AVX2:
// the corners gathered (or, for a row of windows, loaded), the rectangle sums in int32, then
// per lane the same single IEEE operations in the same order as the scalar code (int to
// float, weight times sum, sums, times 1/sigma, the compare, float to double, the double
// add), so each lane's result is the scalar one bit for bit. Built with -mavx2 and
// -ffp-contract=off (no FMA either way).
#include <immintrin.h>

#include <cstddef>
#include <cstdint>

namespace handtrack::simd
{

namespace
{

// corner(j, c): the integral image at corner offset c of windows j to j + 7.
template <class Corner>
std::size_t stump_lanes(Corner corner, const float *norm, double *t, std::size_t n,
			const int (*o)[4], const float *weight, bool three, float threshold,
			float left, float right)
{
	const __m256 w0 = _mm256_set1_ps(weight[0]), w1 = _mm256_set1_ps(weight[1]),
		     w2 = _mm256_set1_ps(weight[2]), th = _mm256_set1_ps(threshold),
		     lv = _mm256_set1_ps(left), rv = _mm256_set1_ps(right);
	std::size_t j = 0;
	auto rect = [&](const int *c) {
		const __m256i a = corner(j, c[0]), b = corner(j, c[1]), d = corner(j, c[2]),
			      e = corner(j, c[3]);
		return _mm256_cvtepi32_ps(
			_mm256_add_epi32(_mm256_sub_epi32(_mm256_sub_epi32(a, b), d), e));
	};
	for (; j + 8 <= n; j += 8) {
		__m256 v =
			_mm256_add_ps(_mm256_mul_ps(w0, rect(o[0])), _mm256_mul_ps(w1, rect(o[1])));
		if (three)
			v = _mm256_add_ps(v, _mm256_mul_ps(w2, rect(o[2])));
		v = _mm256_mul_ps(v, _mm256_loadu_ps(norm + j));
		const __m256 pick = _mm256_blendv_ps(rv, lv, _mm256_cmp_ps(v, th, _CMP_LT_OQ));
		const __m256d lo = _mm256_cvtps_pd(_mm256_castps256_ps128(pick));
		const __m256d hi = _mm256_cvtps_pd(_mm256_extractf128_ps(pick, 1));
		_mm256_storeu_pd(t + j, _mm256_add_pd(_mm256_loadu_pd(t + j), lo));
		_mm256_storeu_pd(t + j + 4, _mm256_add_pd(_mm256_loadu_pd(t + j + 4), hi));
	}
	return j;
}

// The corners of eight windows at p, p + step, ... (step 1 or 2). At step 2, sixteen
// loaded and the even ones kept; the last load reads one past the eighth window's corner,
// and the integral image leaves room for it.
inline __m256i row_corners(const std::int32_t *p, int step)
{
	if (step == 1)
		return _mm256_loadu_si256(reinterpret_cast<const __m256i *>(p));
	const float *f = reinterpret_cast<const float *>(p);
	const __m256 lo = _mm256_loadu_ps(f), hi = _mm256_loadu_ps(f + 8);
	// Per 128-bit half: lo0 lo2 hi0 hi2 | lo4 lo6 hi4 hi6; then the 64-bit pairs in order.
	const __m256 packed = _mm256_shuffle_ps(lo, hi, _MM_SHUFFLE(2, 0, 2, 0));
	return _mm256_castpd_si256(
		_mm256_permute4x64_pd(_mm256_castps_pd(packed), _MM_SHUFFLE(3, 1, 2, 0)));
}

} // namespace

std::size_t haar_stump_avx2(const std::int32_t *sum, const int *offset, int step, const float *norm,
			    double *t, std::size_t n, const int (*o)[4], const float *weight,
			    bool three, float threshold, float left, float right)
{
	// Eight windows next to each other along a row (offsets step apart: each gap is at
	// least step, and more from one row to the next) are loaded as a row's are.
	auto corner = [&](std::size_t j, int c) {
		const int *at = offset + j;
		if (at[7] - at[0] == 7 * step)
			return row_corners(sum + at[0] + c, step);
		const __m256i base = _mm256_loadu_si256(reinterpret_cast<const __m256i *>(at));
		return _mm256_i32gather_epi32(sum, _mm256_add_epi32(base, _mm256_set1_epi32(c)), 4);
	};
	return stump_lanes(corner, norm, t, n, o, weight, three, threshold, left, right);
}

std::size_t haar_stump_row_avx2(const std::int32_t *row, int step, const float *norm, double *t,
				std::size_t n, const int (*o)[4], const float *weight, bool three,
				float threshold, float left, float right)
{
	auto corner = [&](std::size_t j, int c) {
		return row_corners(row + c + std::size_t(step) * j, step);
	};
	return stump_lanes(corner, norm, t, n, o, weight, three, threshold, left, right);
}

} // namespace handtrack::simd
