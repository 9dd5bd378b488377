// Stage 3: background subtraction (Zivkovic's MOG2). Input: BGR frame.
// Output: foreground mask, 255 = foreground (shadows excluded).
// State: the mixture model; it learns on every update_every-th frame.
#pragma once

#include "handtrack/config.hpp"
#include "handtrack/gaussian_mixture.hpp"

#include <opencv2/core.hpp>
#include <opencv2/video/background_segm.hpp>

#include <memory>

namespace handtrack
{

class BackgroundModel
{
public:
	// kernels: Fast runs handtrack's GaussianMixtureBackground (OpenCV's masks, no heap
	// per frame, rows over pool), Reference cv::BackgroundSubtractorMOG2.
	explicit BackgroundModel(const BackgroundConfig &config,
				 Kernels kernels = Kernels::Reference, RowPool *pool = nullptr);
	void apply(const cv::Mat &bgr, cv::Mat &foreground);
	void reset();

private:
	BackgroundConfig config_;
	cv::Ptr<cv::BackgroundSubtractorMOG2> mog2_;
	Kernels kernels_;
	RowPool *pool_;
	std::unique_ptr<GaussianMixtureBackground> mixture_; // made on the first frame
	void subtract(const cv::Mat &bgr, double rate);
	long frame_ = 0;
	cv::Mat raw_;
	cv::Mat small_, small_foreground_; // at 1/downscale
};

} // namespace handtrack
