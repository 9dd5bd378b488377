#include "handtrack/gaussian_mixture.hpp"

#include "simd/mixture.hpp"

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>

namespace handtrack
{

namespace simd
{
#if defined(HANDTRACK_MIXTURE_SSE2)
int mixture_row_sse2(const MixtureRow &row);
#endif
#if defined(HANDTRACK_MIXTURE_AVX2)
int mixture_row_avx2(const MixtureRow &row);
#endif
#if defined(HANDTRACK_MIXTURE_NEON)
int mixture_row_neon(const MixtureRow &row);
#endif
} // namespace simd

// isa_available() reports the LBP kernels; the mixture kernels are built by the same CMake
// blocks, and this keeps the two in step.
#if defined(HANDTRACK_LBP_SSE2) != defined(HANDTRACK_MIXTURE_SSE2) ||                              \
	defined(HANDTRACK_LBP_AVX2) != defined(HANDTRACK_MIXTURE_AVX2) ||                          \
	defined(HANDTRACK_LBP_NEON) != defined(HANDTRACK_MIXTURE_NEON)
#error "the mixture kernels must be built for exactly the ISAs of the LBP kernels"
#endif

namespace
{

using simd::kMixtureFields;
using simd::kMixtureGroup;

// isa was checked available.
int (*kernel_for(Isa isa))(const simd::MixtureRow &)
{
	switch (isa) {
	case Isa::Scalar:
		return nullptr;
	case Isa::Sse2:
#if defined(HANDTRACK_MIXTURE_SSE2)
		return simd::mixture_row_sse2;
#else
		break;
#endif
	case Isa::Avx2:
#if defined(HANDTRACK_MIXTURE_AVX2)
		return simd::mixture_row_avx2;
#else
		break;
#endif
	case Isa::Neon:
#if defined(HANDTRACK_MIXTURE_NEON)
		return simd::mixture_row_neon;
#else
		break;
#endif
	}
	return nullptr;
}

// One field of mode m of the pixel whose lane in its group px points at.
inline float &at(float *px, int m, int f)
{
	return px[(m * kMixtureFields + f) * kMixtureGroup];
}

inline float at(const float *px, int m, int f)
{
	return px[(m * kMixtureFields + f) * kMixtureGroup];
}

// Modes i and i - 1 of a pixel trade places.
inline void swap_down(float *px, int i)
{
	for (int f = 0; f < kMixtureFields; ++f)
		std::swap(at(px, i, f), at(px, i - 1, f));
}

} // namespace

struct GaussianMixtureBackground::Frame {
	const cv::Mat *bgr;
	cv::Mat *mask;
	float alpha; // the learning rate
	float prune; // -alpha * cT
};

// A shadow: a scaled-down colour a * mean of one of the background modes, tau < a <= 1,
// within var_threshold of it after the scaling (Prati et al., as OpenCV has it).
bool GaussianMixtureBackground::is_shadow(const float *data, int modes, const float *px, float tb,
					  float ratio, float tau)
{
	float total = 0;
	for (int m = 0; m < modes; ++m) {
		const float mean[3] = {at(px, m, simd::kMeanB), at(px, m, simd::kMeanG),
				       at(px, m, simd::kMeanR)};
		float num = 0.0f, den = 0.0f;
		for (int c = 0; c < 3; ++c) {
			num += data[c] * mean[c];
			den += mean[c] * mean[c];
		}
		if (den == 0)
			return false;
		if (num <= den && num >= tau * den) {
			const float a = num / den;
			float dist2a = 0.0f;
			for (int c = 0; c < 3; ++c) {
				const float d = a * mean[c] - data[c];
				dist2a += d * d;
			}
			if (dist2a < tb * at(px, m, simd::kVariance) * a * a)
				return true;
		}
		total += at(px, m, simd::kWeight);
		if (total > ratio)
			return false;
	}
	return false;
}

GaussianMixtureBackground::GaussianMixtureBackground(const GaussianMixtureParams &params,
						     cv::Size max_size, RowPool *pool, Isa isa)
    : p_(params), pool_(pool), isa_(isa), max_size_(max_size)
{
	if (!isa_available(isa))
		throw std::invalid_argument("GaussianMixtureBackground: instruction set '" +
					    std::string(to_string(isa)) +
					    "' is not available on this build or CPU");
	kernel_ = kernel_for(isa);
	p_.mixtures = std::clamp(p_.mixtures, 1, 255);
	start(max_size_);
	frames_ = 0;
}

int GaussianMixtureBackground::groups(int cols) const
{
	return (cols + kMixtureGroup - 1) / kMixtureGroup;
}

std::span<const float> GaussianMixtureBackground::model() const
{
	return {model_.data(), size_t(groups(size_.width)) * size_t(size_.height) *
				       size_t(p_.mixtures) * kMixtureFields * kMixtureGroup};
}

std::span<const std::uint8_t> GaussianMixtureBackground::modes_in_use() const
{
	return {used_.data(), size_t(groups(size_.width)) * kMixtureGroup * size_t(size_.height)};
}

void GaussianMixtureBackground::start(cv::Size size)
{
	if (size.width > max_size_.width || size.height > max_size_.height)
		max_size_ = {std::max(size.width, max_size_.width),
			     std::max(size.height, max_size_.height)};
	const size_t k = size_t(p_.mixtures);
	// Sized once for the largest frame; a smaller one uses the front.
	const size_t most =
		size_t(groups(max_size_.width)) * kMixtureGroup * size_t(max_size_.height);
	if (used_.size() < most) {
		model_.assign(most * k * kMixtureFields, 0.0f);
		used_.assign(most, 0);
	}
	const int bands = pool_ ? pool_->threads() : 1;
	if (row_buffers_.size() < size_t(bands) * size_t(max_size_.width) * 3)
		row_buffers_.assign(size_t(bands) * size_t(max_size_.width) * 3, 0.0f);
	size_ = size;
	const size_t n = size_t(groups(size.width)) * kMixtureGroup * size_t(size.height);
	std::fill_n(model_.begin(), n * k * kMixtureFields, 0.0f);
	std::fill_n(used_.begin(), n, 0);
}

void GaussianMixtureBackground::apply(const cv::Mat &bgr, cv::Mat &mask, double rate)
{
	CV_Assert(bgr.type() == CV_8UC3);
	if (frames_ == 0 || rate >= 1 || bgr.size() != size_)
		start(bgr.size());
	++frames_;
	// OpenCV's schedule: the given rate from the second frame on, else 1 / min(2n, history).
	const double alpha = rate >= 0 && frames_ > 1
				     ? rate
				     : 1.0 / std::min(2.0 * double(frames_), double(p_.history));
	mask.create(bgr.size(), CV_8U);
	const Frame f{&bgr, &mask, float(alpha), float(-alpha * p_.complexity_reduction)};
	auto body = [this, &f](int band, int begin, int end) { rows(f, band, begin, end); };
	if (pool_)
		pool_->run(bgr.rows, body);
	else
		body(0, 0, bgr.rows);
}

void GaussianMixtureBackground::rows(const Frame &f, int band, int begin, int end)
{
	const int cols = f.bgr->cols;
	const size_t row_floats =
		size_t(groups(cols)) * size_t(p_.mixtures) * kMixtureFields * kMixtureGroup;
	const size_t row_used = size_t(groups(cols)) * kMixtureGroup;
	const size_t group_floats = size_t(p_.mixtures) * kMixtureFields * kMixtureGroup;
	float *row = row_buffers_.data() + size_t(band) * size_t(max_size_.width) * 3;
	for (int y = begin; y < end; ++y) {
		const uchar *in = f.bgr->ptr<uchar>(y);
		for (int i = 0; i < cols * 3; ++i)
			row[i] = float(in[i]);
		float *model = model_.data() + size_t(y) * row_floats;
		std::uint8_t *used = used_.data() + size_t(y) * row_used;
		uchar *out = f.mask->ptr<uchar>(y);
		int x = 0;
		if (kernel_) {
			const simd::MixtureRow a{row,
						 model,
						 used,
						 out,
						 cols,
						 p_.mixtures,
						 f.alpha,
						 1.f - f.alpha,
						 f.prune,
						 p_.var_threshold,
						 p_.var_threshold_gen,
						 p_.background_ratio,
						 p_.var_init,
						 p_.var_min,
						 p_.var_max,
						 p_.shadow_threshold,
						 p_.detect_shadows,
						 p_.shadow_value};
			x = kernel_(a);
		}
		for (; x < cols; ++x)
			pixel(f, row + 3 * x,
			      model + size_t(x / kMixtureGroup) * group_floats + x % kMixtureGroup,
			      used[x], out[x]);
	}
}

// The update and classification of one pixel (data its colour, px its lane of its group),
// OpenCV's, and the kernels' oracle.
void GaussianMixtureBackground::pixel(const Frame &f, const float *data, float *px,
				      std::uint8_t &used, uchar &out) const
{
	using simd::kMeanB;
	using simd::kVariance;
	using simd::kWeight;
	const int k = p_.mixtures;
	const float alpha = f.alpha, keep = 1.f - alpha, prune = f.prune;
	const float tb = p_.var_threshold, ratio = p_.background_ratio, tg = p_.var_threshold_gen;
	bool background = false, fits = false;
	int modes = used;
	float total = 0.f;
	for (int m = 0; m < modes; ++m) {
		float weight = keep * at(px, m, kWeight) + prune;
		int swaps = 0;
		if (!fits) {
			const float var = at(px, m, kVariance);
			float d[3];
			d[0] = at(px, m, kMeanB) - data[0];
			d[1] = at(px, m, kMeanB + 1) - data[1];
			d[2] = at(px, m, kMeanB + 2) - data[2];
			const float dist2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
			if (total < ratio && dist2 < tb * var)
				background = true;
			if (dist2 < tg * var) {
				fits = true;
				weight += alpha;
				const float step = alpha / weight;
				for (int c = 0; c < 3; ++c)
					at(px, m, kMeanB + c) -= step * d[c];
				float v = var + step * (dist2 - var);
				v = std::max(v, p_.var_min);
				v = std::min(v, p_.var_max);
				at(px, m, kVariance) = v;
				// Only this mode's weight grew: bubble it up.
				for (int i = m; i > 0; --i) {
					if (weight < at(px, i - 1, kWeight))
						break;
					++swaps;
					swap_down(px, i);
				}
			}
		}
		if (weight < -prune) {
			weight = 0.0;
			--modes;
		}
		at(px, m - swaps, kWeight) = weight;
		total += weight;
	}
	const float inv = std::abs(total) > FLT_EPSILON ? 1.f / total : 0.f;
	for (int m = 0; m < modes; ++m)
		at(px, m, kWeight) *= inv;
	if (!fits && alpha > 0.f) {
		// Replace the weakest mode, or add one.
		const int m = modes == k ? k - 1 : modes++;
		if (modes == 1) {
			at(px, m, kWeight) = 1.f;
		} else {
			at(px, m, kWeight) = alpha;
			for (int i = 0; i < modes - 1; ++i)
				at(px, i, kWeight) *= keep;
		}
		for (int c = 0; c < 3; ++c)
			at(px, m, kMeanB + c) = data[c];
		at(px, m, kVariance) = p_.var_init;
		for (int i = modes - 1; i > 0; --i) {
			if (alpha < at(px, i - 1, kWeight))
				break;
			swap_down(px, i);
		}
	}
	used = std::uint8_t(modes);
	out = background ? 0
	      : p_.detect_shadows && is_shadow(data, modes, px, tb, ratio, p_.shadow_threshold)
		      ? p_.shadow_value
		      : 255;
}

} // namespace handtrack
