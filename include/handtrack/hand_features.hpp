// Stage: the hand/non-hand feature vector of one image region (ALGORITHM.md
// section 2, thesis section 5.2).
// Input: a BGR image and a rectangle in it (a cluster's bounding box, a dataset
// crop). Output: a row of floats.
// Steps: crop -> greyscale -> Gaussian blur (so that resizing does not alias)
// -> resize to 40x30 (width x height) -> LBP -> the feature form.
// Skin filtering: codes count only at skin pixels of the 40x30 patch. Skin is a
// fixed colour rule on the resized colour patch (YCrCb, Cr in [133, 173] and
// Cb in [77, 127], Chai and Ngan 1999), the same in training and in the
// tracker, so a model sees the same features in both.
// State: the 40x30 scratch images, allocated at construction, and buffers for the
// crop-sized ones, sized for crops of a 320x240 frame and grown (once) for larger
// ones; the steady state allocates nothing. Cost: one grey conversion and blur of
// the crop, two resizes, one 40x30 LBP, one pass.
#pragma once

#include "handtrack/config.hpp"
#include "handtrack/downscale.hpp"
#include "handtrack/gaussian_blur.hpp"
#include "handtrack/lbp.hpp"

#include <opencv2/core.hpp>

#include <array>
#include <string>
#include <string_view>

namespace handtrack
{

// The thesis' three forms, plus the forms tried to go past it.
enum class FeatureForm {
	Image,  // the 1,200 codes, row-major; a non-skin code is 0 when filtering
	Local,  // 2x2 regions x 256 bins = 1,024, each region normalised to sum 1
	Global, // 256 bins normalised to sum 1
};
std::string_view to_string(FeatureForm f);
bool parse_feature_form(std::string_view name, FeatureForm &out);

struct FeatureSpec {
	LbpVariant lbp = LbpVariant::Extended;
	FeatureForm form = FeatureForm::Global;
	bool skin_filter = true;
	bool operator==(const FeatureSpec &) const = default;
};

constexpr int kPatchWidth = 40;
constexpr int kPatchHeight = 30;

// The fixed skin colour rule above over a whole BGR image: mask 255 at skin.
// Shared by the feature extractor and the dataset's skin-coloured negatives.
void skin_rule_mask(const cv::Mat &bgr, cv::Mat &mask);
// The same through cv::cvtColor and cv::inRange: the reference and the test oracle.
void skin_rule_mask_opencv(const cv::Mat &bgr, cv::Mat &mask);

// Length of the feature vector of a spec.
int feature_length(const FeatureSpec &spec);
// "elbp-global-skin" style name, for tables and logs.
std::string describe(const FeatureSpec &spec);

class FeatureExtractor
{
public:
	// kernels Fast: our bit-exact, heap-free versions of the OpenCV calls that Reference
	// makes (the grey conversion, the blur, the INTER_AREA resizes, the colour rule), with
	// those calls as the fallback for what ours refuse; the features are the same.
	explicit FeatureExtractor(const FeatureSpec &spec, Kernels kernels = Kernels::Fast);
	const FeatureSpec &spec() const { return spec_; }
	int length() const { return feature_length(spec_); }

	// Writes length() floats to out. bgr: CV_8UC3. box is clipped to the
	// image; an empty clipped box gives all zeros and returns false.
	// The blur before the resize has sigma 0.5 x sqrt(s^2 - 1) source pixels
	// per axis, s the downscale factor (crop / patch size); no blur where the
	// crop is not larger than the patch, so a 40x30 crop is used as it is.
	bool compute(const cv::Mat &bgr, const cv::Rect &box, float *out);

	// The 40x30 intermediate images of the last compute(), for tests.
	const cv::Mat &patch_grey() const { return grey_; }
	const cv::Mat &patch_skin() const { return skin_; }
	const cv::Mat &patch_codes() const { return codes_; }
	// Where each scratch image's pixels are, for the test that the steady
	// state reuses them (a moved pointer is a reallocation).
	std::array<const uchar *, 5> scratch_data() const
	{
		return {colour_.data, grey_full_.data, grey_.data, skin_.data, codes_.data};
	}

private:
	// patch: crop resized to the 40x30 patch with INTER_AREA.
	void patch_of(const cv::Mat &crop, AreaResize &resize, cv::Mat &patch);

	FeatureSpec spec_;
	Kernels kernels_;
	// grey_full_ and blurred_ (the reference's) are capacity buffers for the crop-sized
	// images: each call uses a top-left view of them, so they grow only when a crop is
	// larger than any before. The others are 40x30.
	cv::Mat colour_, grey_full_, blurred_, grey_, ycrcb_, skin_, codes_;
	ExactGaussianBlur blur_;
	AreaResize grey_resize_, colour_resize_;
};

} // namespace handtrack
