// A stage of HaarCascade (src/haar_cascade.cpp) over eight windows at a time with AVX2: the
// corners loaded lane by lane (or, for windows next to each other along a row, as a row), the
// rectangle sums in int32, then per lane the same single IEEE operations in the same order as the
// scalar code (int to float, weight times sum, sums, times 1/sigma, the compare, float to
// double, the double add), so each lane's stage sum is the scalar one bit for bit. Built
// with -mavx2 and -ffp-contract=off (no FMA either way).
//
// Group by group, each through the whole stage, so that the sums stay in registers.
#include "handtrack/haar_cascade.hpp"

#include <immintrin.h>

#include <cstddef>
#include <cstdint>

namespace handtrack::simd
{

namespace
{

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

// rect(node, k): the sums of the node's rectangle k over the group's eight windows, as float.
// Returns the lanes that pass, one bit each.
template <class Rect>
int run_stage(Rect rect, __m256 norm, const HaarCascade::Node *node, int count, float threshold)
{
	const __m256d th = _mm256_set1_pd(double(threshold));
	__m256d lo = _mm256_setzero_pd(), hi = _mm256_setzero_pd();
	for (const HaarCascade::Node *end = node + count; node != end; ++node) {
		__m256 v = _mm256_add_ps(
			_mm256_mul_ps(_mm256_set1_ps(node->weight[0]), rect(*node, 0)),
			_mm256_mul_ps(_mm256_set1_ps(node->weight[1]), rect(*node, 1)));
		if (node->three)
			v = _mm256_add_ps(
				v, _mm256_mul_ps(_mm256_set1_ps(node->weight[2]), rect(*node, 2)));
		v = _mm256_mul_ps(v, norm);
		const __m256 pick = _mm256_blendv_ps(
			_mm256_set1_ps(node->right), _mm256_set1_ps(node->left),
			_mm256_cmp_ps(v, _mm256_set1_ps(node->threshold), _CMP_LT_OQ));
		lo = _mm256_add_pd(lo, _mm256_cvtps_pd(_mm256_castps256_ps128(pick)));
		hi = _mm256_add_pd(hi, _mm256_cvtps_pd(_mm256_extractf128_ps(pick, 1)));
	}
	// OpenCV's test: a stage sum below the threshold rejects.
	return (_mm256_movemask_pd(_mm256_cmp_pd(lo, th, _CMP_NLT_UQ)) |
		_mm256_movemask_pd(_mm256_cmp_pd(hi, th, _CMP_NLT_UQ)) << 4);
}

inline __m256 rect_sum(__m256i a, __m256i b, __m256i d, __m256i e)
{
	return _mm256_cvtepi32_ps(_mm256_add_epi32(_mm256_sub_epi32(_mm256_sub_epi32(a, b), d), e));
}

// corners(c): the integral image at corner offset c of the group's eight windows, taken for
// each corner of each rectangle.
template <class Corners>
int stage_group(Corners corners, __m256 norm, const HaarCascade::Node *node, int count,
		float threshold)
{
	return run_stage(
		[&](const HaarCascade::Node &n, int k) {
			const int *c = n.o[k];
			return rect_sum(corners(c[0]), corners(c[1]), corners(c[2]), corners(c[3]));
		},
		norm, node, count, threshold);
}

// The same with each of the stage's distinct corners (shared, listed of them; the nodes' c
// index them) taken once, all before the nodes run: 1.07x faster through the cascade where
// they are fewer than 4 in 5 of the corners its rectangles name. The same values, so the
// same sums.
template <class Corners>
int stage_group_shared(Corners corners, __m256 norm, const HaarCascade::Node *node, int count,
		       float threshold, const int *shared, int listed)
{
	alignas(32) __m256i taken[HaarCascade::max_shared_corners];
	for (int i = 0; i < listed; ++i)
		taken[i] = corners(shared[i]);
	return run_stage(
		[&](const HaarCascade::Node &n, int k) {
			const std::uint16_t *c = n.c[k];
			return rect_sum(taken[c[0]], taken[c[1]], taken[c[2]], taken[c[3]]);
		},
		norm, node, count, threshold);
}

inline void store_pass(std::uint8_t *pass, int bits)
{
	for (int k = 0; k < 8; ++k)
		pass[k] = std::uint8_t((bits >> k) & 1);
}

} // namespace

std::size_t haar_stage_avx2(const std::int32_t *sum, const int *offset, int step, const float *norm,
			    std::uint8_t *pass, std::size_t n, const HaarCascade::Node *node,
			    int count, float threshold, const int *shared, int shared_count)
{
	std::size_t j = 0;
	for (; j + 8 <= n; j += 8) {
		const int *at = offset + j;
		const __m256 nv = _mm256_loadu_ps(norm + j);
		int bits;
		// Eight windows next to each other along a row (offsets step apart: each gap
		// is at least step, and more from one row to the next) are loaded as a row's
		// are.
		if (at[7] - at[0] == 7 * step) {
			const std::int32_t *p = sum + at[0];
			bits = stage_group([&](int c) { return row_corners(p + c, step); }, nv,
					   node, count, threshold);
		} else {
			// Each corner with eight scalar loads into a vector: on the CPU we measure
			// on, that is 1.3x faster through the cascade than vpgatherdd
			// (docs/results/performance.md).
			auto scattered = [&](int c) {
				const std::int32_t *q = sum + c;
				return _mm256_setr_epi32(q[at[0]], q[at[1]], q[at[2]], q[at[3]],
							 q[at[4]], q[at[5]], q[at[6]], q[at[7]]);
			};
			bits = shared ? stage_group_shared(scattered, nv, node, count, threshold,
							   shared, shared_count)
				      : stage_group(scattered, nv, node, count, threshold);
		}
		store_pass(pass + j, bits);
	}
	return j;
}

std::size_t haar_stage_row_avx2(const std::int32_t *row, int step, const float *norm,
				std::uint8_t *pass, std::size_t n, const HaarCascade::Node *node,
				int count, float threshold)
{
	std::size_t j = 0;
	for (; j + 8 <= n; j += 8) {
		const std::int32_t *p = row + std::size_t(step) * j;
		const int bits = stage_group([&](int c) { return row_corners(p + c, step); },
					     _mm256_loadu_ps(norm + j), node, count, threshold);
		store_pass(pass + j, bits);
	}
	return j;
}

std::size_t haar_gate_row_avx2(const std::int32_t *sum_row, const std::uint32_t *sq_row, int step,
			       const int *inner, double inner_area, std::size_t n, float *norm,
			       std::uint8_t *gate)
{
	const __m256d area = _mm256_set1_pd(inner_area), one = _mm256_set1_pd(1.0),
		      zero = _mm256_setzero_pd(), limit = _mm256_set1_pd(1e-1),
		      two31 = _mm256_set1_pd(2147483648.0);
	const __m128i flip = _mm_set1_epi32(int(0x80000000u));
	std::size_t j = 0;
	for (; j + 8 <= n; j += 8) {
		const std::size_t at = std::size_t(step) * j;
		auto rect = [&](const std::int32_t *p) {
			const __m256i a = row_corners(p + inner[0], step),
				      b = row_corners(p + inner[1], step),
				      c = row_corners(p + inner[2], step),
				      d = row_corners(p + inner[3], step);
			return _mm256_add_epi32(_mm256_sub_epi32(_mm256_sub_epi32(a, b), c), d);
		};
		const __m256i s = rect(sum_row + at);
		const __m256i q = rect(reinterpret_cast<const std::int32_t *>(sq_row) + at);
		int bits = 0;
		__m128 half[2];
		for (int h = 0; h < 2; ++h) {
			const __m128i s4 =
				h ? _mm256_extracti128_si256(s, 1) : _mm256_castsi256_si128(s);
			const __m128i q4 =
				h ? _mm256_extracti128_si256(q, 1) : _mm256_castsi256_si128(q);
			const __m256d ds = _mm256_cvtepi32_pd(s4);
			// The square sums are unsigned: shifted into int32's range and back,
			// exactly.
			const __m256d dq =
				_mm256_add_pd(_mm256_cvtepi32_pd(_mm_xor_si128(q4, flip)), two31);
			const __m256d nf =
				_mm256_sub_pd(_mm256_mul_pd(area, dq), _mm256_mul_pd(ds, ds));
			const __m256d positive = _mm256_cmp_pd(nf, zero, _CMP_GT_OQ);
			const __m128 nv = _mm256_cvtpd_ps(_mm256_div_pd(
				one, _mm256_sqrt_pd(_mm256_blendv_pd(one, nf, positive))));
			const __m256d small = _mm256_cmp_pd(
				_mm256_mul_pd(area, _mm256_cvtps_pd(nv)), limit, _CMP_LT_OQ);
			bits |= _mm256_movemask_pd(_mm256_and_pd(positive, small)) << (4 * h);
			half[h] = nv;
		}
		_mm256_storeu_ps(norm + j, _mm256_set_m128(half[1], half[0]));
		store_pass(gate + j, bits);
	}
	return j;
}

void haar_integral_row_avx2(const std::uint8_t *p, int w, const std::int32_t *sum_above,
			    const std::uint32_t *sq_above, std::int32_t *sum_row,
			    std::uint32_t *sq_row)
{
	// Sums modulo 2^32 in any grouping are the scalar running sums: eight pixels' prefix
	// sums within each 128-bit half, the low half's total carried into the high half,
	// then the row's running total so far.
	auto prefix = [](__m256i v) {
		v = _mm256_add_epi32(v, _mm256_slli_si256(v, 4));
		v = _mm256_add_epi32(v, _mm256_slli_si256(v, 8));
		const __m256i low_total = _mm256_shuffle_epi32(v, _MM_SHUFFLE(3, 3, 3, 3));
		return _mm256_add_epi32(v, _mm256_permute2x128_si256(low_total, low_total, 0x08));
	};
	const __m256i last = _mm256_set1_epi32(7);
	__m256i rs = _mm256_setzero_si256(), rq = _mm256_setzero_si256();
	sum_row[0] = 0;
	sq_row[0] = 0;
	int x = 0;
	for (; x + 8 <= w; x += 8) {
		const __m256i v = _mm256_cvtepu8_epi32(
			_mm_loadl_epi64(reinterpret_cast<const __m128i *>(p + x)));
		const __m256i s = _mm256_add_epi32(prefix(v), rs);
		const __m256i q = _mm256_add_epi32(prefix(_mm256_mullo_epi32(v, v)), rq);
		rs = _mm256_permutevar8x32_epi32(s, last);
		rq = _mm256_permutevar8x32_epi32(q, last);
		auto store = [&](auto *row, const auto *above, __m256i r) {
			const __m256i a = _mm256_loadu_si256(
				reinterpret_cast<const __m256i *>(above + x + 1));
			_mm256_storeu_si256(reinterpret_cast<__m256i *>(row + x + 1),
					    _mm256_add_epi32(a, r));
		};
		store(sum_row, sum_above, s);
		store(sq_row, sq_above, q);
	}
	std::int32_t s = _mm256_cvtsi256_si32(rs);
	std::uint32_t q = std::uint32_t(_mm256_cvtsi256_si32(rq));
	for (; x < w; ++x) {
		const std::uint32_t v = p[x];
		s += std::int32_t(v);
		q += v * v;
		sum_row[x + 1] = sum_above[x + 1] + s;
		sq_row[x + 1] = sq_above[x + 1] + q;
	}
}

int haar_resize_row_avx2(const std::uint8_t *s, int sw, int x, int end, const int *xo,
			 const int *xc, std::uint16_t *r)
{
	// Eight outputs whose pixel pairs lie within 16 bytes of the first: one load, and a
	// byte shuffle puts each output's pair (p0, p1) side by side; then (256 - c1) p0 + c1 p1
	// per output is one multiply-add of words, at most 256 * 255, which the unsigned pack
	// keeps. Wider groups (factors above about 2, the small scales) stop the loop.
	const __m128i one = _mm_set1_epi8(1);
	const __m256i full = _mm256_set1_epi32(256);
	for (; x + 8 <= end; x += 8) {
		const int base = xo[x];
		if (xo[x + 7] + 1 - base > 15 || base + 16 > sw)
			break;
		const __m256i d = _mm256_sub_epi32(
			_mm256_loadu_si256(reinterpret_cast<const __m256i *>(xo + x)),
			_mm256_set1_epi32(base));
		// The eight differences as bytes, then each beside itself plus one.
		const __m128i d16 =
			_mm_packus_epi32(_mm256_castsi256_si128(d), _mm256_extracti128_si256(d, 1));
		const __m128i d8 = _mm_packus_epi16(d16, d16);
		const __m128i control = _mm_unpacklo_epi8(d8, _mm_add_epi8(d8, one));
		const __m128i pairs = _mm_shuffle_epi8(
			_mm_loadu_si128(reinterpret_cast<const __m128i *>(s + base)), control);
		const __m256i c1 = _mm256_loadu_si256(reinterpret_cast<const __m256i *>(xc + x));
		const __m256i w =
			_mm256_or_si256(_mm256_sub_epi32(full, c1), _mm256_slli_epi32(c1, 16));
		const __m256i v = _mm256_madd_epi16(_mm256_cvtepu8_epi16(pairs), w);
		const __m256i packed = _mm256_permute4x64_epi64(_mm256_packus_epi32(v, v),
								_MM_SHUFFLE(3, 1, 2, 0));
		_mm_storeu_si128(reinterpret_cast<__m128i *>(r + x),
				 _mm256_castsi256_si128(packed));
	}
	return x;
}

} // namespace handtrack::simd
