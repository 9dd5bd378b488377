// One stump of HaarCascade (src/haar_cascade.cpp) over eight windows at a time with AVX2:
// the corners gathered, the rectangle sums in int32, then per lane the same single IEEE
// operations in the same order as the scalar code (int to float, weight times sum, sums,
// times 1/sigma, the compare, float to double, the double add), so each lane's result is
// the scalar one bit for bit. Built with -mavx2 and -ffp-contract=off (no FMA either way).
#include <immintrin.h>

#include <cstddef>
#include <cstdint>

namespace handtrack::simd
{

std::size_t haar_stump_avx2(const std::int32_t *sum, const int *offset, const float *norm,
			    double *t, std::size_t n, const int (*o)[4], const float *weight,
			    bool three, float threshold, float left, float right)
{
	const __m256 w0 = _mm256_set1_ps(weight[0]), w1 = _mm256_set1_ps(weight[1]),
		     w2 = _mm256_set1_ps(weight[2]), th = _mm256_set1_ps(threshold),
		     lv = _mm256_set1_ps(left), rv = _mm256_set1_ps(right);
	auto rect = [&](__m256i base, const int *c) {
		const __m256i a = _mm256_i32gather_epi32(
			sum, _mm256_add_epi32(base, _mm256_set1_epi32(c[0])), 4);
		const __m256i b = _mm256_i32gather_epi32(
			sum, _mm256_add_epi32(base, _mm256_set1_epi32(c[1])), 4);
		const __m256i d = _mm256_i32gather_epi32(
			sum, _mm256_add_epi32(base, _mm256_set1_epi32(c[2])), 4);
		const __m256i e = _mm256_i32gather_epi32(
			sum, _mm256_add_epi32(base, _mm256_set1_epi32(c[3])), 4);
		return _mm256_cvtepi32_ps(
			_mm256_add_epi32(_mm256_sub_epi32(_mm256_sub_epi32(a, b), d), e));
	};
	std::size_t j = 0;
	for (; j + 8 <= n; j += 8) {
		const __m256i base =
			_mm256_loadu_si256(reinterpret_cast<const __m256i *>(offset + j));
		__m256 v = _mm256_add_ps(_mm256_mul_ps(w0, rect(base, o[0])),
					 _mm256_mul_ps(w1, rect(base, o[1])));
		if (three)
			v = _mm256_add_ps(v, _mm256_mul_ps(w2, rect(base, o[2])));
		v = _mm256_mul_ps(v, _mm256_loadu_ps(norm + j));
		const __m256 pick = _mm256_blendv_ps(rv, lv, _mm256_cmp_ps(v, th, _CMP_LT_OQ));
		const __m256d lo = _mm256_cvtps_pd(_mm256_castps256_ps128(pick));
		const __m256d hi = _mm256_cvtps_pd(_mm256_extractf128_ps(pick, 1));
		_mm256_storeu_pd(t + j, _mm256_add_pd(_mm256_loadu_pd(t + j), lo));
		_mm256_storeu_pd(t + j + 4, _mm256_add_pd(_mm256_loadu_pd(t + j + 4), hi));
	}
	return j;
}

} // namespace handtrack::simd
