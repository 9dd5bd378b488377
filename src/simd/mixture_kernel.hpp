// The Gaussian mixture's row kernel (src/gaussian_mixture.cpp's update and classification
// of a pixel, a vector of neighbouring pixels at a time), written once with OpenCV's
// universal intrinsics and compiled once per instruction set, as the LBP and colour kernels
// are: each src/simd/mixture_<isa>.cpp sets up its ISA, defines HANDTRACK_MIXTURE_NS and
// includes this file.
//
// Every lane does the scalar code's float operations in its order, which is what keeps it
// OpenCV's bit for bit. Each ISA's file is built as gaussian_mixture.cpp is: on x86-64 no
// multiply-add is fused anywhere (its baseline has none; the AVX2 file is built with
// -ffp-contract=off); on AArch64 GCC fuses a multiply into the add that alone uses it, in
// the scalar code and in Debian's OpenCV alike, and in these lanes the same ones, their
// expressions being the scalar ones (CMakeLists.txt; the tests compare them under
// qemu-aarch64). Where the scalar code branches per pixel, the lanes compute both sides and
// blend with a mask, and only loops that no lane needs are cut short. Two consequences:
// - std::max(v, lo) and std::min(v, hi) are blends on a comparison, not v_max and v_min,
//   whose NaN rule differs from std::max's (a NaN mean or variance is possible: a fitted
//   mode of weight 0 at a learning rate 0 divides 0 by 0, in OpenCV too);
// - a pruned mode's weight is written before the fitted mode bubbles toward the front and
//   moves with it, while the bubble compares the weight before pruning, as the scalar code
//   does.
#pragma once

#if !defined(HANDTRACK_MIXTURE_NS)
#error "define HANDTRACK_MIXTURE_NS (the ISA's namespace) before including mixture_kernel.hpp"
#endif

#include "mixture.hpp"

#include <opencv2/core/hal/intrin.hpp>

#include <cfloat>
#include <cstddef>
#include <cstdint>
#include <cstring>

#if !CV_SIMD
#error "mixture_kernel.hpp needs OpenCV universal intrinsics (CV_SIMD) for this ISA"
#endif

// v_float32 division is IEEE's everywhere but on 32-bit ARM (a refined reciprocal
// estimate); there the kernel does nothing and the scalar code does every pixel.
#if CV_NEON && !CV_SIMD128_64F
#define HANDTRACK_MIXTURE_VECTOR 0
#else
#define HANDTRACK_MIXTURE_VECTOR 1
#endif

namespace handtrack::simd::HANDTRACK_MIXTURE_NS
{

#if HANDTRACK_MIXTURE_VECTOR

using cv::v_float32;
using cv::v_int32;

constexpr int kLanes = v_float32::nlanes;
static_assert(kMixtureGroup % kLanes == 0, "a vector must not straddle two groups");

// One field of mode m of the lanes at base (a group, or its second half).
inline float *field(float *base, int m, int f)
{
	return base + (m * kMixtureFields + f) * kMixtureGroup;
}

inline v_float32 load(float *base, int m, int f)
{
	return cv::vx_load(field(base, m, f));
}

inline void store(float *base, int m, int f, const v_float32 &v)
{
	cv::v_store(field(base, m, f), v);
}

inline v_float32 as_mask(const v_int32 &m)
{
	return cv::v_reinterpret_as_f32(m);
}

inline v_int32 as_int(const v_float32 &m)
{
	return cv::v_reinterpret_as_s32(m);
}

// a & ~b
inline v_float32 and_not(const v_float32 &a, const v_float32 &b)
{
	return as_mask(as_int(a) & ~as_int(b));
}

// Swaps every field of modes i and i - 1 in the lanes of mask.
inline void swap_down(float *base, int i, const v_float32 &mask)
{
	for (int f = 0; f < kMixtureFields; ++f) {
		const v_float32 hi = load(base, i, f), lo = load(base, i - 1, f);
		store(base, i, f, cv::v_select(mask, lo, hi));
		store(base, i - 1, f, cv::v_select(mask, hi, lo));
	}
}

// is_shadow() of src/gaussian_mixture.cpp per lane, for the lanes of ask.
inline v_float32 shadows(float *base, const v_float32 &b, const v_float32 &g, const v_float32 &r,
			 const v_int32 &modes, v_float32 ask, const MixtureRow &a)
{
	const v_float32 zero = cv::vx_setzero_f32(), tau = cv::vx_setall_f32(a.tau);
	const v_float32 tb = cv::vx_setall_f32(a.tb), ratio = cv::vx_setall_f32(a.ratio);
	v_float32 yes = zero, total = zero;
	const int most = cv::v_reduce_max(modes);
	for (int m = 0; m < most; ++m) {
		const v_float32 active = ask & as_mask(cv::vx_setall_s32(m) < modes);
		if (!cv::v_check_any(active))
			break;
		const v_float32 mb = load(base, m, kMeanB), mg = load(base, m, kMeanG),
				mr = load(base, m, kMeanR);
		// From 0, as the scalar sums go (0 + -0 is +0).
		v_float32 num = zero, den = zero;
		num = num + b * mb;
		den = den + mb * mb;
		num = num + g * mg;
		den = den + mg * mg;
		num = num + r * mr;
		den = den + mr * mr;
		const v_float32 black = den == zero;
		const v_float32 scaled = and_not(active, black) & (num <= den) & (num >= tau * den);
		const v_float32 s = num / den;
		const v_float32 db = s * mb - b, dg = s * mg - g, dr = s * mr - r;
		v_float32 dist2 = zero;
		dist2 = dist2 + db * db;
		dist2 = dist2 + dg * dg;
		dist2 = dist2 + dr * dr;
		const v_float32 shadow = scaled & (dist2 < tb * load(base, m, kVariance) * s * s);
		yes = yes | shadow;
		total = total + load(base, m, kWeight);
		// Decided: black (no), a shadow, or past the background's weight (no).
		ask = and_not(ask, (active & (black | shadow | (total > ratio))));
	}
	return yes;
}

// A row's parameters in every lane, made once per row: the model's stores could alias the
// row's fields as far as the compiler knows, so taken from it they would be loaded and
// broadcast again for every vector.
struct Broadcast {
	v_float32 alpha, keep, prune, unprune, tb, tg, ratio, var_min, var_max;
	// A learning rate of 0, and every variance a mode can hold within the clamp.
	bool still;
	explicit Broadcast(const MixtureRow &a)
	    : alpha(cv::vx_setall_f32(a.alpha)), keep(cv::vx_setall_f32(a.keep)),
	      prune(cv::vx_setall_f32(a.prune)), unprune(cv::vx_setall_f32(-a.prune)),
	      tb(cv::vx_setall_f32(a.tb)), tg(cv::vx_setall_f32(a.tg)),
	      ratio(cv::vx_setall_f32(a.ratio)), var_min(cv::vx_setall_f32(a.var_min)),
	      var_max(cv::vx_setall_f32(a.var_max)),
	      still(a.alpha == 0.f && a.var_min <= a.var_init && a.var_init <= a.var_max)
	{
	}
};

// The pixels of one vector: bgr their interleaved colours, base the first of their lanes
// in the group. Inlined into the row loop, so that the broadcasts stay in registers.
#if defined(__GNUC__)
__attribute__((always_inline))
#endif
inline void
pixels(const MixtureRow &a, const Broadcast &row, float *base, const float *bgr, std::uint8_t *used,
       std::uint8_t *mask)
{
	const v_float32 zero = cv::vx_setzero_f32();
	const v_float32 alpha = row.alpha, keep = row.keep, prune = row.prune,
			unprune = row.unprune;
	const v_float32 tb = row.tb, tg = row.tg, ratio = row.ratio;
	const v_float32 var_min = row.var_min, var_max = row.var_max;
	v_float32 b, g, r;
	cv::v_load_deinterleave(bgr, b, g, r);
	v_int32 modes = cv::v_reinterpret_as_s32(cv::vx_load_expand_q(used));
	const int most = cv::v_reduce_max(modes);
	v_float32 fits = zero, background = zero, total = zero;
	for (int m = 0; m < most; ++m) {
		// Pruning shrinks a lane's modes under the loop, as the scalar loop's bound.
		const v_float32 active = as_mask(cv::vx_setall_s32(m) < modes);
		if (!cv::v_check_any(active))
			break;
		const v_float32 old = load(base, m, kWeight);
		v_float32 weight = keep * old + prune;
		const v_float32 open = and_not(active, fits);
		v_float32 fit = zero;
		if (cv::v_check_any(open)) {
			const v_float32 var = load(base, m, kVariance);
			const v_float32 mb = load(base, m, kMeanB), mg = load(base, m, kMeanG),
					mr = load(base, m, kMeanR);
			const v_float32 db = mb - b, dg = mg - g, dr = mr - r;
			const v_float32 dist2 = db * db + dg * dg + dr * dr;
			background = background | (open & (total < ratio) & (dist2 < tb * var));
			fit = open & (dist2 < tg * var);
			if (cv::v_check_any(fit)) {
				fits = fits | fit;
				weight = cv::v_select(fit, weight + alpha, weight);
				// Between updates (learning rate 0) a fitted mode of positive
				// weight moves by step = 0 / weight = +0 times finite distances:
				// its means and variance would be stored back as they are (no
				// mean is -0, which minus +0 would not give back: none is set to
				// -0, nor can a subtraction or a fused multiply-subtract round to
				// it; the variance was clamped when stored, or born as var_init,
				// which still checks is within the clamp). Only a weight of 0
				// makes the step NaN.
				if (!row.still || cv::v_check_any(and_not(fit, weight > zero))) {
					const v_float32 step = alpha / weight;
					store(base, m, kMeanB,
					      cv::v_select(fit, mb - step * db, mb));
					store(base, m, kMeanG,
					      cv::v_select(fit, mg - step * dg, mg));
					store(base, m, kMeanR,
					      cv::v_select(fit, mr - step * dr, mr));
					v_float32 v = var + step * (dist2 - var);
					v = cv::v_select(v < var_min, var_min, v);
					v = cv::v_select(var_max < v, var_max, v);
					store(base, m, kVariance, cv::v_select(fit, v, var));
				}
			}
		}
		const v_float32 pruned = active & (weight < unprune);
		const v_float32 kept = cv::v_select(pruned, zero, weight);
		modes = modes + as_int(pruned); // a true lane is -1
		store(base, m, kWeight, cv::v_select(active, kept, old));
		total = cv::v_select(active, total + kept, total);
		// The fitted mode moves up past the modes whose weight is not above its own; a
		// swap no lane takes is not made (the fitted mode is most often the first, or
		// stays where it is).
		v_float32 rising = fit;
		for (int i = m; i > 0; --i) {
			rising = and_not(rising, weight < load(base, i - 1, kWeight));
			if (!cv::v_check_any(rising))
				break;
			swap_down(base, i, rising);
		}
	}
	const v_float32 eps = cv::vx_setall_f32(FLT_EPSILON);
	const v_float32 inv =
		cv::v_select(cv::v_abs(total) > eps, cv::vx_setall_f32(1.0f) / total, zero);
	for (int m = 0; m < most; ++m) {
		const v_float32 active = as_mask(cv::vx_setall_s32(m) < modes);
		const v_float32 w = load(base, m, kWeight);
		store(base, m, kWeight, cv::v_select(active, w * inv, w));
	}
	const v_float32 lost = and_not(as_mask(cv::vx_setall_s32(-1)), fits);
	if (a.alpha > 0.f && cv::v_check_any(lost)) {
		// The new mode goes last, in place of the weakest when all are in use.
		const v_int32 k = cv::vx_setall_s32(a.mixtures);
		const v_float32 full = as_mask(modes == k);
		const v_int32 place = cv::v_select(as_int(full), k - cv::vx_setall_s32(1), modes);
		modes = cv::v_select(as_int(lost), place + cv::vx_setall_s32(1), modes);
		const v_int32 lost_place = cv::v_select(as_int(lost), place, cv::vx_setzero_s32());
		const int last = cv::v_reduce_max(lost_place);
		const v_float32 var_init = cv::vx_setall_f32(a.var_init);
		const v_float32 first = as_mask(place == cv::vx_setzero_s32());
		const v_float32 born = cv::v_select(first, cv::vx_setall_f32(1.0f), alpha);
		for (int m = 0; m <= last; ++m) {
			const v_int32 mv = cv::vx_setall_s32(m);
			const v_float32 older = lost & as_mask(mv < place);
			const v_float32 here = lost & as_mask(mv == place);
			const v_float32 w = load(base, m, kWeight);
			store(base, m, kWeight,
			      cv::v_select(here, born, cv::v_select(older, w * keep, w)));
			if (cv::v_check_any(here)) {
				store(base, m, kVariance,
				      cv::v_select(here, var_init, load(base, m, kVariance)));
				store(base, m, kMeanB,
				      cv::v_select(here, b, load(base, m, kMeanB)));
				store(base, m, kMeanG,
				      cv::v_select(here, g, load(base, m, kMeanG)));
				store(base, m, kMeanR,
				      cv::v_select(here, r, load(base, m, kMeanR)));
			}
		}
		// Up past the modes of weight not above alpha; each lane starts at its place.
		v_float32 stopped = zero;
		for (int i = last; i > 0; --i) {
			const v_float32 moving =
				and_not(lost & as_mask(cv::vx_setall_s32(i) <= place), stopped);
			const v_float32 stop = moving & (alpha < load(base, i - 1, kWeight));
			stopped = stopped | stop;
			const v_float32 swap = and_not(moving, stop);
			if (cv::v_check_any(swap))
				swap_down(base, i, swap);
		}
	}
	v_float32 shadow = zero;
	if (a.shadows)
		shadow = shadows(base, b, g, r, modes,
				 and_not(as_mask(cv::vx_setall_s32(-1)), background), a);
	const v_int32 out =
		cv::v_select(as_int(background), cv::vx_setzero_s32(),
			     cv::v_select(as_int(shadow), cv::vx_setall_s32(a.shadow_value),
					  cv::vx_setall_s32(255)));
	// Both byte rows at once: the modes' lanes, then the mask's (each <= 255).
	const cv::v_int16 both = cv::v_reinterpret_as_s16(cv::v_pack_u(modes, out));
	std::uint8_t bytes[cv::v_uint8::nlanes];
	cv::v_store(bytes, cv::v_pack_u(both, both));
	std::memcpy(used, bytes, kLanes);
	std::memcpy(mask, bytes + kLanes, kLanes);
}

// The row's whole groups; returns how many pixels that is (the caller does the rest).
inline int mixture_row(const MixtureRow &a)
{
	const int groups = a.cols / kMixtureGroup;
	const int stride = a.mixtures * kMixtureFields * kMixtureGroup;
	const Broadcast row(a);
	for (int grp = 0; grp < groups; ++grp) {
		float *model = a.model + std::ptrdiff_t(grp) * stride;
		const int x0 = grp * kMixtureGroup;
		for (int l = 0; l < kMixtureGroup; l += kLanes)
			pixels(a, row, model + l, a.bgr + 3 * (x0 + l), a.used + x0 + l,
			       a.mask + x0 + l);
	}
	cv::vx_cleanup();
	return groups * kMixtureGroup;
}

#else

inline int mixture_row(const MixtureRow &)
{
	return 0;
}

#endif

} // namespace handtrack::simd::HANDTRACK_MIXTURE_NS
