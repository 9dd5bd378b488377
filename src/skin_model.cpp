#include "handtrack/skin_model.hpp"

#include "handtrack/colour_bins.hpp"
#include "handtrack/mask_fill.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

namespace handtrack
{

SkinModel::SkinModel(const SkinConfig &config, Kernels kernels) : config_(config), kernels_(kernels)
{
	// Both kernels' segment_bins() read it.
	every_bin_.assign(kEveryBin, 0);
	if (kernels_ != Kernels::Fast)
		return;
	const int rows = config_.hue_bins, cols = config_.sat_bins;
	sample_.create(rows, cols, CV_32F);
	face_hist_.create(rows, cols, CV_32F);
	frame_hist_.create(rows, cols, CV_32F);
	hist_.create(rows, cols, CV_32F);
	ratio_.create(rows, cols, CV_32F);
	lut_.create(rows, cols, CV_8U);
	const double sigma = config_.histogram_blur_sigma;
	if (sigma > 0.0) {
		// cv::GaussianBlur's choice for float images: 4 sigma each side, odd.
		const int ksize = cvRound(sigma * 4 * 2 + 1) | 1;
		const cv::Mat k = cv::getGaussianKernel(ksize, sigma, CV_32F);
		gaussian_.assign(k.ptr<float>(), k.ptr<float>() + ksize);
		pad_ = std::max(1, int(std::ceil(3 * sigma)));
		padded_.create(rows + 2 * pad_, cols, CV_32F);
		filtered_.create(rows + 2 * pad_, cols, CV_32F);
		wide_row_.resize(size_t(cols + 2 * (ksize / 2)));
	}
}

void SkinModel::sample_disc(const cv::Rect &face, double radius_fraction, cv::Point &centre,
			    int &radius)
{
	centre = cv::Point(face.x + face.width / 2, face.y + face.height / 2);
	radius = std::max(1, int(std::lround(face.width * radius_fraction)));
}

void SkinModel::accumulate(const cv::Mat &hsv, const cv::Mat &mask, cv::Mat &hist) const
{
	hist.create(config_.hue_bins, config_.sat_bins, CV_32F);
	hist.setTo(0);
	for (int y = 0; y < hsv.rows; ++y) {
		const cv::Vec3b *p = hsv.ptr<cv::Vec3b>(y);
		const uchar *m = mask.empty() ? nullptr : mask.ptr<uchar>(y);
		for (int x = 0; x < hsv.cols; ++x) {
			if (m && !m[x])
				continue;
			if (p[x][2] < config_.min_value || p[x][1] < config_.min_saturation)
				continue;
			const int hb =
				std::min(config_.hue_bins - 1, p[x][0] * config_.hue_bins / 180);
			const int sb = p[x][1] * config_.sat_bins / 256;
			hist.at<float>(hb, sb) += 1.0f;
		}
	}
}

// Smooths a hue x saturation histogram; hue wraps around (red is at both ends): the rows
// are padded by wrapping 3 sigma each side, then blurred with the border replicated.
void SkinModel::blur_histogram(cv::Mat &hist)
{
	const double sigma = config_.histogram_blur_sigma;
	if (sigma <= 0.0)
		return;
	if (kernels_ != Kernels::Fast) {
		const int pad = std::max(1, int(std::ceil(3 * sigma)));
		cv::Mat padded;
		cv::copyMakeBorder(hist, padded, pad, pad, 0, 0, cv::BORDER_WRAP);
		cv::GaussianBlur(padded, padded, cv::Size(0, 0), sigma, sigma,
				 cv::BORDER_REPLICATE);
		padded.rowRange(pad, pad + hist.rows).copyTo(hist);
		return;
	}
	const int rows = hist.rows, cols = hist.cols, prows = rows + 2 * pad_;
	const int taps = int(gaussian_.size()), radius = taps / 2;
	const float *g = gaussian_.data();
	for (int r = 0; r < prows; ++r) {
		const int src = ((r - pad_) % rows + rows) % rows;
		std::copy_n(hist.ptr<float>(src), cols, padded_.ptr<float>(r));
	}
	// Each output is 0 plus the taps' products in tap order, as a scalar loop over the taps
	// would add them, so the lanes' sums are that loop's to the bit; the loops run tap by
	// tap over whole rows (which the compiler vectorises), the border replicated once into
	// a wider row instead of clamped per tap.
	float *wide = wide_row_.data();
	for (int r = 0; r < prows; ++r) {
		const float *in = padded_.ptr<float>(r);
		std::fill_n(wide, radius, in[0]);
		std::copy_n(in, cols, wide + radius);
		std::fill_n(wide + radius + cols, radius, in[cols - 1]);
		float *out = filtered_.ptr<float>(r);
		std::fill_n(out, cols, 0.0f);
		for (int j = 0; j < taps; ++j) {
			const float k = g[j], *w = wide + j;
			for (int c = 0; c < cols; ++c)
				out[c] += k * w[c];
		}
	}
	for (int r = 0; r < rows; ++r) {
		float *out = hist.ptr<float>(r);
		std::fill_n(out, cols, 0.0f);
		for (int i = 0; i < taps; ++i) {
			const float k = g[i];
			const float *in = filtered_.ptr<float>(
				std::clamp(r + pad_ + i - radius, 0, prows - 1));
			for (int c = 0; c < cols; ++c)
				out[c] += k * in[c];
		}
	}
}

void SkinModel::normalise_sum(cv::Mat &hist) const
{
	if (kernels_ != Kernels::Fast) {
		const double s = cv::sum(hist)[0];
		if (s > 0)
			hist *= 1.0 / s;
		return;
	}
	double s = 0.0;
	for (int r = 0; r < hist.rows; ++r)
		for (int c = 0; c < hist.cols; ++c)
			s += hist.at<float>(r, c);
	if (!(s > 0))
		return;
	const double k = 1.0 / s;
	for (int r = 0; r < hist.rows; ++r)
		for (int c = 0; c < hist.cols; ++c)
			hist.at<float>(r, c) = float(hist.at<float>(r, c) * k);
}

// The disc around the nose as a mask of the frame: the same cv::circle for both paths.
bool SkinModel::disc_mask(cv::Size frame, const cv::Rect &face_box)
{
	const cv::Rect face = face_box & cv::Rect(0, 0, frame.width, frame.height);
	if (face.empty())
		return false;
	cv::Point centre;
	int radius;
	sample_disc(face, config_.sample_radius_fraction, centre, radius);
	disc_.create(frame, CV_8U);
	fill_mask(disc_, 0);
	cv::circle(disc_, centre, radius, cv::Scalar(255), cv::FILLED);
	// A pixel wider each way than cv::circle draws.
	disc_box_ = cv::Rect(centre.x - radius - 1, centre.y - radius - 1, 2 * radius + 3,
			     2 * radius + 3) &
		    cv::Rect(0, 0, frame.width, frame.height);
	return true;
}

bool SkinModel::learn(const cv::Mat &hsv, const cv::Rect &face_box)
{
	if (!disc_mask(hsv.size(), face_box))
		return false;
	accumulate(hsv, disc_, sample_);
	return learn_histogram(sample_);
}

bool SkinModel::learn_bins(const cv::Mat &bins, const cv::Rect &face_box)
{
	if (!disc_mask(bins.size(), face_box))
		return false;
	sample_.create(config_.hue_bins, config_.sat_bins, CV_32F);
	std::fill_n(sample_.ptr<float>(), sample_.total(), 0.0f);
	float *h = sample_.ptr<float>();
	// Only the disc's square can hold it: the same pixels in the same order as a scan of
	// the whole frame.
	const cv::Rect &square = disc_box_;
	for (int y = square.y; y < square.y + square.height; ++y) {
		const std::uint16_t *b = bins.ptr<std::uint16_t>(y);
		const uchar *m = disc_.ptr<uchar>(y);
		for (int x = square.x; x < square.x + square.width; ++x)
			if (m[x] && b[x] != kGatedBin)
				h[b[x]] += 1.0f;
	}
	return learn_histogram(sample_);
}

bool SkinModel::learn_histogram(cv::Mat &hist)
{
	bool any = false;
	for (int r = 0; r < hist.rows && !any; ++r)
		for (int c = 0; c < hist.cols && !any; ++c)
			any = hist.at<float>(r, c) > 0.0f; // counts: none is negative
	if (!any)
		return false;
	blur_histogram(hist);
	normalise_sum(hist);
	const bool replace = !ready_ || config_.model_update_rate >= 1.0 || face_hist_.empty();
	if (kernels_ != Kernels::Fast) {
		if (replace)
			face_hist_ = hist.clone();
		else
			face_hist_ = face_hist_ * (1.0 - config_.model_update_rate) +
				     hist * config_.model_update_rate;
	} else if (replace) {
		hist.copyTo(face_hist_);
	} else {
		const double keep = 1.0 - config_.model_update_rate,
			     add = config_.model_update_rate;
		for (int r = 0; r < hist.rows; ++r)
			for (int c = 0; c < hist.cols; ++c) {
				float &f = face_hist_.at<float>(r, c);
				f = float(f * keep + hist.at<float>(r, c) * add);
			}
	}
	ready_ = true;
	rebuild();
	return true;
}

void SkinModel::observe_frame(const cv::Mat &hsv)
{
	if (!config_.background_ratio)
		return;
	accumulate(hsv, cv::Mat(), sample_);
	observe_histogram(sample_);
}

void SkinModel::observe_counts(std::span<const std::int32_t> counts)
{
	if (!config_.background_ratio)
		return;
	sample_.create(config_.hue_bins, config_.sat_bins, CV_32F);
	float *h = sample_.ptr<float>();
	for (size_t i = 0; i < counts.size() && i < sample_.total(); ++i)
		h[i] = float(counts[i]); // exact: a frame has fewer than 2^24 pixels
	observe_histogram(sample_);
}

void SkinModel::observe_histogram(cv::Mat &hist)
{
	blur_histogram(hist);
	normalise_sum(hist);
	hist.copyTo(frame_hist_);
	have_frame_ = true;
	if (ready_)
		rebuild();
}

void SkinModel::rebuild()
{
	if (kernels_ == Kernels::Fast) {
		rebuild_in_place();
		copy_table();
		return;
	}
	cv::Mat p;
	if (config_.background_ratio && have_frame_) {
		// Bayes: P(skin | c) = P(c | skin) P(skin) / P(c), with P(c) the
		// frame's own histogram; ratio_prior keeps rare colours finite.
		p = face_hist_ / (frame_hist_ + config_.ratio_prior);
	} else {
		p = face_hist_.clone();
	}
	double maxv = 0.0;
	cv::minMaxLoc(p, nullptr, &maxv);
	// cv::normalize(NORM_MINMAX, 0, 255) as the OpenCV back-projection
	// tutorial does; the minimum of a histogram with empty bins is 0.
	hist_ = maxv > 0 ? p * (255.0 / maxv) : p;
	hist_.convertTo(lut_, CV_8U); // rounds like cv::calcBackProject does
	copy_table();
}

void SkinModel::copy_table()
{
	// lut_ is continuous (made so, or by convertTo); the entries past it stay 0.
	std::copy_n(lut_.ptr<uchar>(), lut_.total(), every_bin_.begin());
}

// rebuild()'s arithmetic in loops over the buffers the constructor made.
void SkinModel::rebuild_in_place()
{
	const bool ratio = config_.background_ratio && have_frame_;
	const float prior = float(config_.ratio_prior);
	float maxv = 0.0f;
	for (int r = 0; r < ratio_.rows; ++r)
		for (int c = 0; c < ratio_.cols; ++c) {
			float v = face_hist_.at<float>(r, c);
			if (ratio)
				v = v / (frame_hist_.at<float>(r, c) + prior);
			ratio_.at<float>(r, c) = v;
			maxv = std::max(maxv, v);
		}
	const double k = maxv > 0 ? 255.0 / maxv : 1.0;
	for (int r = 0; r < ratio_.rows; ++r)
		for (int c = 0; c < ratio_.cols; ++c) {
			const float v = float(ratio_.at<float>(r, c) * k);
			hist_.at<float>(r, c) = v;
			lut_.at<uchar>(r, c) = cv::saturate_cast<uchar>(v);
		}
}

void SkinModel::segment(const cv::Mat &hsv, cv::Mat &prob, cv::Mat &mask) const
{
	prob.create(hsv.size(), CV_8U);
	mask.create(hsv.size(), CV_8U);
	if (!ready_) {
		prob.setTo(0);
		mask.setTo(0);
		return;
	}
	const int hb = config_.hue_bins, sb = config_.sat_bins, thr = config_.threshold;
	for (int y = 0; y < hsv.rows; ++y) {
		const cv::Vec3b *p = hsv.ptr<cv::Vec3b>(y);
		uchar *o = prob.ptr<uchar>(y);
		uchar *m = mask.ptr<uchar>(y);
		for (int x = 0; x < hsv.cols; ++x) {
			uchar v = 0;
			if (p[x][2] >= config_.min_value && p[x][1] >= config_.min_saturation) {
				const int h = std::min(hb - 1, p[x][0] * hb / 180);
				const int s = p[x][1] * sb / 256;
				v = lut_.at<uchar>(h, s);
			}
			o[x] = v;
			m[x] = v > thr ? 255 : 0;
		}
	}
	blur_and_threshold(prob, mask);
}

void SkinModel::segment_bins(const cv::Mat &bins, cv::Mat &prob, cv::Mat &mask, Isa isa) const
{
	prob.create(bins.size(), CV_8U);
	mask.create(bins.size(), CV_8U);
	if (!ready_) {
		fill_mask(prob, 0);
		fill_mask(mask, 0);
		return;
	}
	back_project(bins,
		     isa == Isa::Avx2
			     ? std::span<const std::uint8_t>(lut_.ptr<uchar>(), lut_.total())
			     : std::span<const std::uint8_t>(every_bin_),
		     prob, isa);
	cv::threshold(prob, mask, config_.threshold, 255, cv::THRESH_BINARY);
	blur_and_threshold(prob, mask);
}

void SkinModel::blur_and_threshold(cv::Mat &prob, cv::Mat &mask) const
{
	const int thr = config_.threshold;
	if (config_.probability_blur > 0) {
		// A sparse histogram makes the map speckled; smoothing it before
		// the threshold lets a hand's pixels vote for their neighbours.
		const int k = 2 * config_.probability_blur + 1;
		cv::GaussianBlur(prob, prob, cv::Size(k, k), 0);
		cv::threshold(prob, mask, thr, 255, cv::THRESH_BINARY);
	}
}

} // namespace handtrack
