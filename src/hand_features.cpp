#include "handtrack/hand_features.hpp"

#include "handtrack/colour_bins.hpp"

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
constexpr int kCrLow = 133, kCrHigh = 173, kCbLow = 77, kCbHigh = 127;

// cv::cvtColor(COLOR_BGR2YCrCb) then cv::inRange with the bounds above, pixel for pixel and
// without the intermediate image: OpenCV's 8-bit conversion is 14-bit fixed point (Y rounded
// first, then Cr and Cb from it), coefficients 0.299, 0.587, 0.114, 0.713 and 0.564 scaled by
// 2^14 (color_yuv.simd.hpp). tests/hand_features_test.cpp checks every one of the 2^24 colours.
void skin_rule_into(const cv::Mat &bgr, cv::Mat &mask)
{
	constexpr int shift = 14, half = 1 << (shift - 1), delta = 128 << shift;
	constexpr int r_to_y = 4899, g_to_y = 9617, b_to_y = 1868, to_cr = 11682, to_cb = 9241;
	mask.create(bgr.size(), CV_8UC1);
	for (int y = 0; y < bgr.rows; ++y) {
		const uchar *in = bgr.ptr<uchar>(y);
		uchar *out = mask.ptr<uchar>(y);
		for (int x = 0; x < bgr.cols; ++x, in += 3) {
			const int b = in[0], g = in[1], r = in[2];
			const int luma = (b * b_to_y + g * g_to_y + r * r_to_y + half) >> shift;
			const int cr = cv::saturate_cast<uchar>(
				((r - luma) * to_cr + delta + half) >> shift);
			const int cb = cv::saturate_cast<uchar>(
				((b - luma) * to_cb + delta + half) >> shift);
			out[x] = cr >= kCrLow && cr <= kCrHigh && cb >= kCbLow && cb <= kCbHigh
					 ? 255
					 : 0;
		}
	}
}

// The same through OpenCV, the reference kernels' way.
void skin_rule_opencv(const cv::Mat &bgr, cv::Mat &ycrcb, cv::Mat &mask)
{
	cv::cvtColor(bgr, ycrcb, cv::COLOR_BGR2YCrCb);
	cv::inRange(ycrcb, cv::Scalar(0, kCrLow, kCbLow), cv::Scalar(255, kCrHigh, kCbHigh), mask);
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
	if (bgr.type() != CV_8UC3)
		throw std::invalid_argument("skin_rule_mask: image must be CV_8UC3, got " +
					    cv::typeToString(bgr.type()));
	skin_rule_into(bgr, mask);
}

void skin_rule_mask_opencv(const cv::Mat &bgr, cv::Mat &mask)
{
	cv::Mat ycrcb;
	skin_rule_opencv(bgr, ycrcb, mask);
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

FeatureExtractor::FeatureExtractor(const FeatureSpec &spec, Kernels kernels)
    : spec_(spec), kernels_(kernels),
      // The patch from crops up to a 320x240 frame, enlarged from any smaller one; larger
      // crops grow the buffers once.
      blur_(cv::Size(320, 240)),
      grey_resize_(cv::Size(320, 240), cv::Size(kPatchWidth, kPatchHeight), 1),
      colour_resize_(cv::Size(320, 240), cv::Size(kPatchWidth, kPatchHeight), 3)
{
	grey_full_.create(240, 320, CV_8UC1);
	grey_.create(kPatchHeight, kPatchWidth, CV_8UC1);
	colour_.create(kPatchHeight, kPatchWidth, CV_8UC3);
	skin_.create(kPatchHeight, kPatchWidth, CV_8UC1);
}

void FeatureExtractor::patch_of(const cv::Mat &crop, AreaResize &resize, cv::Mat &patch)
{
	const cv::Size size(kPatchWidth, kPatchHeight);
	cv::Mat view;
	if (kernels_ == Kernels::Fast && resize.resize(crop, size, 0, 0, view))
		view.copyTo(patch);
	else
		cv::resize(crop, patch, size, 0, 0, cv::INTER_AREA);
}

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
	const bool fast = kernels_ == Kernels::Fast;

	cv::Mat grey = view_of(grey_full_, clip.size(), CV_8UC1);
	if (fast)
		grey_of_bgr(crop, grey);
	else
		cv::cvtColor(crop, grey, cv::COLOR_BGR2GRAY);
	const double sigma_x = antialias_sigma(double(clip.width) / kPatchWidth);
	const double sigma_y = antialias_sigma(double(clip.height) / kPatchHeight);
	if (sigma_x > 0.0 || sigma_y > 0.0) {
		const cv::Size ksize(kernel_size(sigma_x), kernel_size(sigma_y));
		cv::Mat blurred;
		if (!fast || !blur_.blur(grey, blurred, ksize, sigma_x, sigma_y)) {
			blurred = view_of(blurred_, clip.size(), CV_8UC1);
			// ISOLATED: the view's neighbours in the buffer are stale pixels of
			// earlier crops, not the image around this one.
			cv::GaussianBlur(grey, blurred, ksize, sigma_x, sigma_y,
					 cv::BORDER_REPLICATE | cv::BORDER_ISOLATED);
		}
		grey = blurred;
	}
	patch_of(grey, grey_resize_, grey_);
	lbp(grey_, spec_.lbp, codes_);

	if (spec_.skin_filter) {
		// The colour patch is not blurred: INTER_AREA averages each patch
		// pixel's source pixels already, and the rule is per pixel.
		patch_of(crop, colour_resize_, colour_);
		if (fast)
			skin_rule_into(colour_, skin_);
		else
			skin_rule_opencv(colour_, ycrcb_, skin_);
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
