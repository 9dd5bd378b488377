#include "handtrack/skin_model.hpp"

#include "handtrack/colour_bins.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

namespace handtrack
{

SkinModel::SkinModel(const SkinConfig &config) : config_(config) {}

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

namespace
{

// Smooths a hue x saturation histogram; hue wraps around (red is at both ends).
void blur_histogram(cv::Mat &hist, double sigma)
{
	if (sigma <= 0.0)
		return;
	const int pad = std::max(1, int(std::ceil(3 * sigma)));
	cv::Mat padded;
	cv::copyMakeBorder(hist, padded, pad, pad, 0, 0, cv::BORDER_WRAP);
	cv::GaussianBlur(padded, padded, cv::Size(0, 0), sigma, sigma, cv::BORDER_REPLICATE);
	padded.rowRange(pad, pad + hist.rows).copyTo(hist);
}

void normalise_sum(cv::Mat &hist)
{
	const double s = cv::sum(hist)[0];
	if (s > 0)
		hist *= 1.0 / s;
}

} // namespace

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
	disc_.setTo(0);
	cv::circle(disc_, centre, radius, cv::Scalar(255), cv::FILLED);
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
	sample_.setTo(0);
	float *h = sample_.ptr<float>();
	for (int y = 0; y < bins.rows; ++y) {
		const std::uint16_t *b = bins.ptr<std::uint16_t>(y);
		const uchar *m = disc_.ptr<uchar>(y);
		for (int x = 0; x < bins.cols; ++x)
			if (m[x] && b[x] != kGatedBin)
				h[b[x]] += 1.0f;
	}
	return learn_histogram(sample_);
}

bool SkinModel::learn_histogram(cv::Mat &hist)
{
	if (cv::sum(hist)[0] <= 0.0)
		return false;
	blur_histogram(hist, config_.histogram_blur_sigma);
	normalise_sum(hist);
	if (!ready_ || config_.model_update_rate >= 1.0 || face_hist_.empty())
		face_hist_ = hist.clone();
	else
		face_hist_ = face_hist_ * (1.0 - config_.model_update_rate) +
			     hist * config_.model_update_rate;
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
	blur_histogram(hist, config_.histogram_blur_sigma);
	normalise_sum(hist);
	hist.copyTo(frame_hist_);
	have_frame_ = true;
	if (ready_)
		rebuild();
}

void SkinModel::rebuild()
{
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

void SkinModel::segment_bins(const cv::Mat &bins, cv::Mat &prob, cv::Mat &mask) const
{
	prob.create(bins.size(), CV_8U);
	mask.create(bins.size(), CV_8U);
	if (!ready_) {
		prob.setTo(0);
		mask.setTo(0);
		return;
	}
	back_project(bins, std::span<const std::uint8_t>(lut_.ptr<uchar>(), lut_.total()), prob);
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
