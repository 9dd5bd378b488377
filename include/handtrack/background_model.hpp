// Stage 3: background subtraction (Zivkovic's MOG2). Input: BGR frame.
// Output: foreground mask, 255 = foreground (shadows excluded).
// State: the mixture model; it learns on every update_every-th frame.
#pragma once

#include "handtrack/config.hpp"

#include <opencv2/core.hpp>
#include <opencv2/video/background_segm.hpp>

namespace handtrack
{

class BackgroundModel
{
public:
	explicit BackgroundModel(const BackgroundConfig &config);
	void apply(const cv::Mat &bgr, cv::Mat &foreground);
	void reset();

private:
	BackgroundConfig config_;
	cv::Ptr<cv::BackgroundSubtractorMOG2> mog2_;
	long frame_ = 0;
	cv::Mat raw_;
	cv::Mat small_, small_foreground_; // at 1/downscale
};

} // namespace handtrack
