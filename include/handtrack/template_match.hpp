// Where a grey template best matches inside a grey image, by the normalised correlation
// coefficient (the score of cv::matchTemplate with TM_CCOEFF_NORMED) but without its score
// image, integral images and DFT buffers: nothing on the heap. The hand tracker runs it to
// carry a hand through a merge (ALGORITHM.md, occlusion handling).
//
// Cost: one pass of the template per placement, (W - w + 1)(H - h + 1) w h multiply-adds
// in integers; the sums are exact, the score is computed from them in double.
#pragma once

#include <opencv2/core.hpp>

namespace handtrack
{

struct TemplateMatch {
	double score = 0.0; // -1 to 1
	cv::Point at;       // the template's top-left corner in the image
};

// image, templ: CV_8UC1, templ no larger than image. The first best placement in
// row-major order wins a tie, as cv::minMaxLoc's does. As in OpenCV, a flat window scores
// 0 and a flat template 1 everywhere. False when the sizes or types do not fit.
bool best_template_match(const cv::Mat &image, const cv::Mat &templ, TemplateMatch &best);

} // namespace handtrack
