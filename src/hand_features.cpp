#include "handtrack/hand_features.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>

namespace handtrack
{

namespace
{

constexpr int kPatchPixels = kPatchWidth * kPatchHeight;
constexpr int kBins = 256;

// Chai and Ngan's rule on OpenCV's YCrCb (channels Y, Cr, Cb), bounds inclusive.
const cv::Scalar kSkinLow(0, 133, 77);
const cv::Scalar kSkinHigh(255, 173, 127);

void skin_rule_into(const cv::Mat &bgr, cv::Mat &ycrcb, cv::Mat &mask)
{
	cv::cvtColor(bgr, ycrcb, cv::COLOR_BGR2YCrCb);
	cv::inRange(ycrcb, kSkinLow, kSkinHigh, mask);
}

// The top-left size x type view of buffer, which grows (never shrinks) to
// hold it: crops of varying size then share one allocation.
cv::Mat view_of(cv::Mat &buffer, cv::Size size, int type)
{
	if (buffer.type() != type || buffer.cols < size.width || buffer.rows < size.height)
		buffer.create(std::max(size.height, buffer.rows), std::max(size.width, buffer.cols),
			      type);
	return buffer(cv::Rect(cv::Point(0, 0), size));
}

// The anti-aliasing blur for a downscale by s along one axis. A sampled image
// is taken to be band-limited to sigma 0.5 of its own pixels; at the patch's
// grid that is 0.5 s source pixels, and the crop is already at 0.5, so the
// blur adds sqrt((0.5 s)^2 - 0.5^2) (the rule of SIFT's scale space). None
// when not downscaling: nothing aliases, and a 40x30 crop stays exact.
double antialias_sigma(double s)
{
	return s > 1.0 ? 0.5 * std::sqrt(s * s - 1.0) : 0.0;
}

// Covers +-3 sigma; 1 (no filtering along that axis) for sigma 0.
int kernel_size(double sigma)
{
	return sigma > 0.0 ? 2 * int(std::ceil(3.0 * sigma)) + 1 : 1;
}

void normalise_into(const int *counts, int total, float *out)
{
	// Divided, not multiplied by 1 / total, so that a bin holding every
	// counted pixel is exactly 1.
	for (int b = 0; b < kBins; ++b)
		out[b] = total > 0 ? float(counts[b]) / float(total) : 0.0f;
}

} // namespace

std::string_view to_string(FeatureForm f)
{
	switch (f) {
	case FeatureForm::Image:
		return "image";
	case FeatureForm::Local:
		return "local";
	case FeatureForm::Global:
		return "global";
	}
	return "?";
}

bool parse_feature_form(std::string_view name, FeatureForm &out)
{
	for (FeatureForm f : {FeatureForm::Image, FeatureForm::Local, FeatureForm::Global})
		if (name == to_string(f)) {
			out = f;
			return true;
		}
	return false;
}

void skin_rule_mask(const cv::Mat &bgr, cv::Mat &mask)
{
	cv::Mat ycrcb;
	skin_rule_into(bgr, ycrcb, mask);
}

int feature_length(const FeatureSpec &spec)
{
	switch (spec.form) {
	case FeatureForm::Image:
		return kPatchPixels;
	case FeatureForm::Local:
		return 4 * kBins;
	case FeatureForm::Global:
		return kBins;
	}
	return 0;
}

std::string describe(const FeatureSpec &spec)
{
	return std::string(to_string(spec.lbp)) + "-" + std::string(to_string(spec.form)) + "-" +
	       (spec.skin_filter ? "skin" : "noskin");
}

FeatureExtractor::FeatureExtractor(const FeatureSpec &spec) : spec_(spec) {}

bool FeatureExtractor::compute(const cv::Mat &bgr, const cv::Rect &box, float *out)
{
	if (bgr.type() != CV_8UC3)
		throw std::invalid_argument(
			"FeatureExtractor::compute: image must be CV_8UC3, got " +
			cv::typeToString(bgr.type()));
	const int length = feature_length(spec_);
	const cv::Rect clip = box & cv::Rect(0, 0, bgr.cols, bgr.rows);
	if (clip.empty()) {
		std::fill(out, out + length, 0.0f);
		return false;
	}
	const cv::Mat crop = bgr(clip);
	const cv::Size patch(kPatchWidth, kPatchHeight);

	cv::Mat grey = view_of(grey_full_, clip.size(), CV_8UC1);
	cv::cvtColor(crop, grey, cv::COLOR_BGR2GRAY);
	const double sigma_x = antialias_sigma(double(clip.width) / kPatchWidth);
	const double sigma_y = antialias_sigma(double(clip.height) / kPatchHeight);
	if (sigma_x > 0.0 || sigma_y > 0.0) {
		cv::Mat blurred = view_of(blurred_, clip.size(), CV_8UC1);
		// ISOLATED: the view's neighbours in the buffer are stale pixels of
		// earlier crops, not the image around this one.
		cv::GaussianBlur(grey, blurred,
				 cv::Size(kernel_size(sigma_x), kernel_size(sigma_y)), sigma_x,
				 sigma_y, cv::BORDER_REPLICATE | cv::BORDER_ISOLATED);
		grey = blurred;
	}
	cv::resize(grey, grey_, patch, 0, 0, cv::INTER_AREA);
	lbp(grey_, spec_.lbp, codes_);

	if (spec_.skin_filter) {
		// The colour patch is not blurred: INTER_AREA averages each patch
		// pixel's source pixels already, and the rule is per pixel.
		cv::resize(crop, colour_, patch, 0, 0, cv::INTER_AREA);
		skin_rule_into(colour_, ycrcb_, skin_);
	}
	const bool filter = spec_.skin_filter;

	switch (spec_.form) {
	case FeatureForm::Image:
		for (int y = 0; y < kPatchHeight; ++y) {
			const uchar *c = codes_.ptr<uchar>(y);
			const uchar *s = filter ? skin_.ptr<uchar>(y) : nullptr;
			float *o = out + y * kPatchWidth;
			for (int x = 0; x < kPatchWidth; ++x)
				o[x] = s && !s[x] ? 0.0f : float(c[x]);
		}
		break;
	case FeatureForm::Local: {
		// Quadrants in row-major order: top-left, top-right, bottom-left,
		// bottom-right, each 20x15.
		std::array<std::array<int, kBins>, 4> counts{};
		std::array<int, 4> totals{};
		for (int y = 0; y < kPatchHeight; ++y) {
			const uchar *c = codes_.ptr<uchar>(y);
			const uchar *s = filter ? skin_.ptr<uchar>(y) : nullptr;
			const int qy = y < kPatchHeight / 2 ? 0 : 2;
			for (int x = 0; x < kPatchWidth; ++x) {
				if (s && !s[x])
					continue;
				const int q = qy + (x < kPatchWidth / 2 ? 0 : 1);
				++counts[size_t(q)][c[x]];
				++totals[size_t(q)];
			}
		}
		for (size_t q = 0; q < 4; ++q)
			normalise_into(counts[q].data(), totals[q], out + q * kBins);
		break;
	}
	case FeatureForm::Global: {
		std::array<int, kBins> counts{};
		int total = 0;
		for (int y = 0; y < kPatchHeight; ++y) {
			const uchar *c = codes_.ptr<uchar>(y);
			const uchar *s = filter ? skin_.ptr<uchar>(y) : nullptr;
			for (int x = 0; x < kPatchWidth; ++x) {
				if (s && !s[x])
					continue;
				++counts[c[x]];
				++total;
			}
		}
		normalise_into(counts.data(), total, out);
		break;
	}
	}
	return true;
}

} // namespace handtrack
