// Where a grey template best matches inside a grey image, by the normalised correlation
// coefficient (the score of cv::matchTemplate with TM_CCOEFF_NORMED) but without its score
// image, integral images and DFT buffers on every call. The hand tracker runs it to carry
// a hand through a merge (ALGORITHM.md, occlusion handling).
//
// Cost: (W - w + 1)(H - h + 1) w h multiply-adds of bytes in integers, which the compiler
// vectorises as dot products along the rows; the window sums slide. All sums are exact;
// the score comes from them in double. Slower than OpenCV's DFT for large templates (2 ms
// against 0.3 at 60x63 in a 120x123 window on one core; 0.5 against 0.13 at 40x43), and run
// only on the frames where two hands merge.
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>
#include <vector>

namespace handtrack
{

struct TemplateMatch {
	double score = 0.0; // -1 to 1
	cv::Point at;       // the template's top-left corner in the image
};

class TemplateMatcher
{
public:
	// Scratch for images up to max_width wide, made here; a wider image grows it.
	explicit TemplateMatcher(int max_width = 0) { reserve(max_width); }
	void reserve(int max_width);

	// image, templ: CV_8UC1, templ no larger than image and at most 33,000 pixels wide.
	// The first best placement in row-major order wins a tie, as cv::minMaxLoc's does. As
	// in OpenCV, a flat window scores 0 and a flat template 1 everywhere. False when the
	// sizes or types do not fit.
	bool best(const cv::Mat &image, const cv::Mat &templ, TemplateMatch &out);

private:
	std::vector<std::int32_t> column_sum_, column_sq_; // sliding window sums
	std::vector<std::int64_t> cross_;
};

} // namespace handtrack
