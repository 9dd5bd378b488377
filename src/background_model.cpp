#include "handtrack/background_model.hpp"

#include <opencv2/imgproc.hpp>

namespace handtrack
{

BackgroundModel::BackgroundModel(const BackgroundConfig &config) : config_(config)
{
	reset();
}

void BackgroundModel::reset()
{
	mog2_ = cv::createBackgroundSubtractorMOG2(config_.history, config_.var_threshold,
						   config_.detect_shadows);
	frame_ = 0;
}

void BackgroundModel::apply(const cv::Mat &bgr, cv::Mat &foreground)
{
	if (!config_.enabled) {
		foreground.create(bgr.size(), CV_8U);
		foreground.setTo(255);
		return;
	}
	// The model learns on every update_every-th frame; in between it only
	// classifies (learning rate 0).
	const bool learn = config_.update_every <= 1 || frame_ % config_.update_every == 0;
	++frame_;
	const double rate = learn ? config_.learning_rate : 0.0;
	const cv::Size small(bgr.cols / config_.downscale, bgr.rows / config_.downscale);
	if (config_.downscale <= 1 || small.empty()) {
		mog2_->apply(bgr, raw_, rate);
		// Shadows (127) are not foreground.
		cv::threshold(raw_, foreground, 200, 255, cv::THRESH_BINARY);
		return;
	}
	cv::resize(bgr, small_, small, 0, 0, cv::INTER_AREA);
	mog2_->apply(small_, raw_, rate);
	cv::threshold(raw_, small_foreground_, 200, 255, cv::THRESH_BINARY);
	cv::resize(small_foreground_, foreground, bgr.size(), 0, 0, cv::INTER_NEAREST);
}

} // namespace handtrack
