#include "handtrack/gaussian_mixture.hpp"

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <utility>

namespace handtrack
{

struct GaussianMixtureBackground::Frame {
	const cv::Mat *bgr;
	cv::Mat *mask;
	float alpha; // the learning rate
	float prune; // -alpha * cT
};

// A shadow: a scaled-down colour a * mean of one of the background modes, tau < a <= 1,
// within var_threshold of it after the scaling (Prati et al., as OpenCV has it).
bool GaussianMixtureBackground::is_shadow(const float *data, int modes, const Mode *gmm,
					  const float *mean, float tb, float ratio, float tau)
{
	float total = 0;
	for (int m = 0; m < modes; ++m, mean += 3) {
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
			if (dist2a < tb * gmm[m].variance * a * a)
				return true;
		}
		total += gmm[m].weight;
		if (total > ratio)
			return false;
	}
	return false;
}

GaussianMixtureBackground::GaussianMixtureBackground(const GaussianMixtureParams &params,
						     cv::Size max_size, RowPool *pool)
    : p_(params), pool_(pool), max_size_(max_size)
{
	p_.mixtures = std::clamp(p_.mixtures, 1, 255);
	start(max_size_);
	frames_ = 0;
}

void GaussianMixtureBackground::start(cv::Size size)
{
	if (size.width > max_size_.width || size.height > max_size_.height)
		max_size_ = {std::max(size.width, max_size_.width),
			     std::max(size.height, max_size_.height)};
	const size_t most = size_t(max_size_.area());
	const size_t k = size_t(p_.mixtures);
	// Sized once for the largest frame; a smaller one uses the front.
	if (modes_.size() < most * k) {
		modes_.assign(most * k, Mode{0, 0});
		means_.assign(most * k * 3, 0.0f);
		used_.assign(most, 0);
	}
	const int bands = pool_ ? pool_->threads() : 1;
	if (row_buffers_.size() < size_t(bands) * size_t(max_size_.width) * 3)
		row_buffers_.assign(size_t(bands) * size_t(max_size_.width) * 3, 0.0f);
	size_ = size;
	const size_t n = size_t(size.area());
	std::fill_n(modes_.begin(), n * k, Mode{0, 0});
	std::fill_n(means_.begin(), n * k * 3, 0.0f);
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
	const int cols = f.bgr->cols, k = p_.mixtures;
	const float alpha = f.alpha, keep = 1.f - alpha, prune = f.prune;
	const float tb = p_.var_threshold, ratio = p_.background_ratio, tg = p_.var_threshold_gen;
	float *row = row_buffers_.data() + size_t(band) * size_t(max_size_.width) * 3;
	for (int y = begin; y < end; ++y) {
		const uchar *in = f.bgr->ptr<uchar>(y);
		for (int i = 0; i < cols * 3; ++i)
			row[i] = float(in[i]);
		const float *data = row;
		Mode *gmm = modes_.data() + size_t(y) * size_t(cols) * size_t(k);
		float *mean = means_.data() + size_t(y) * size_t(cols) * size_t(k) * 3;
		std::uint8_t *used = used_.data() + size_t(y) * size_t(cols);
		uchar *out = f.mask->ptr<uchar>(y);
		for (int x = 0; x < cols; ++x, data += 3, gmm += k, mean += k * 3) {
			bool background = false, fits = false;
			int modes = used[x];
			float total = 0.f;
			float *mean_m = mean;
			for (int m = 0; m < modes; ++m, mean_m += 3) {
				float weight = keep * gmm[m].weight + prune;
				int swaps = 0;
				if (!fits) {
					const float var = gmm[m].variance;
					float d[3];
					d[0] = mean_m[0] - data[0];
					d[1] = mean_m[1] - data[1];
					d[2] = mean_m[2] - data[2];
					const float dist2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
					if (total < ratio && dist2 < tb * var)
						background = true;
					if (dist2 < tg * var) {
						fits = true;
						weight += alpha;
						const float step = alpha / weight;
						for (int c = 0; c < 3; ++c)
							mean_m[c] -= step * d[c];
						float v = var + step * (dist2 - var);
						v = std::max(v, p_.var_min);
						v = std::min(v, p_.var_max);
						gmm[m].variance = v;
						// Only this mode's weight grew: bubble it up.
						for (int i = m; i > 0; --i) {
							if (weight < gmm[i - 1].weight)
								break;
							++swaps;
							std::swap(gmm[i], gmm[i - 1]);
							for (int c = 0; c < 3; ++c)
								std::swap(mean[i * 3 + c],
									  mean[(i - 1) * 3 + c]);
						}
					}
				}
				if (weight < -prune) {
					weight = 0.0;
					--modes;
				}
				gmm[m - swaps].weight = weight;
				total += weight;
			}
			const float inv = std::abs(total) > FLT_EPSILON ? 1.f / total : 0.f;
			for (int m = 0; m < modes; ++m)
				gmm[m].weight *= inv;
			if (!fits && alpha > 0.f) {
				// Replace the weakest mode, or add one.
				const int m = modes == k ? k - 1 : modes++;
				if (modes == 1) {
					gmm[m].weight = 1.f;
				} else {
					gmm[m].weight = alpha;
					for (int i = 0; i < modes - 1; ++i)
						gmm[i].weight *= keep;
				}
				for (int c = 0; c < 3; ++c)
					mean[m * 3 + c] = data[c];
				gmm[m].variance = p_.var_init;
				for (int i = modes - 1; i > 0; --i) {
					if (alpha < gmm[i - 1].weight)
						break;
					std::swap(gmm[i], gmm[i - 1]);
					for (int c = 0; c < 3; ++c)
						std::swap(mean[i * 3 + c], mean[(i - 1) * 3 + c]);
				}
			}
			used[x] = std::uint8_t(modes);
			out[x] = background ? 0
				 : p_.detect_shadows && is_shadow(data, modes, gmm, mean, tb, ratio,
								  p_.shadow_threshold)
					 ? p_.shadow_value
					 : 255;
		}
	}
}

} // namespace handtrack
