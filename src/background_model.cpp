#include "handtrack/background_model.hpp"

#include "handtrack/mask_fill.hpp"

#include <opencv2/imgproc.hpp>

namespace handtrack
{

BackgroundModel::BackgroundModel(const BackgroundConfig &config, Kernels kernels, RowPool *pool)
    : config_(config), kernels_(kernels), pool_(pool)
{
	reset();
}

void BackgroundModel::reset()
{
	if (kernels_ == Kernels::Fast) {
		if (mixture_)
			mixture_->reset();
	} else {
		mog2_ = cv::createBackgroundSubtractorMOG2(config_.history, config_.var_threshold,
							   config_.detect_shadows);
	}
	frame_ = 0;
}

// raw_ = the mixture's mask of bgr: 0 background, 127 shadow, 255 foreground.
void BackgroundModel::subtract(const cv::Mat &bgr, double rate)
{
	if (kernels_ != Kernels::Fast) {
		mog2_->apply(bgr, raw_, rate);
		return;
	}
	if (!mixture_) {
		GaussianMixtureParams p;
		p.history = config_.history;
		p.var_threshold = float(config_.var_threshold);
		p.detect_shadows = config_.detect_shadows;
		mixture_ = std::make_unique<GaussianMixtureBackground>(p, bgr.size(), pool_);
	}
	mixture_->apply(bgr, raw_, rate);
}

void BackgroundModel::apply(const cv::Mat &bgr, cv::Mat &foreground)
{
	if (!config_.enabled) {
		foreground.create(bgr.size(), CV_8U);
		fill_mask(foreground, 255);
		return;
	}
	// The model learns on every update_every-th frame; in between it only
	// classifies (learning rate 0).
	const bool learn = config_.update_every <= 1 || frame_ % config_.update_every == 0;
	++frame_;
	const double rate = learn ? config_.learning_rate : 0.0;
	const cv::Size small(bgr.cols / config_.downscale, bgr.rows / config_.downscale);
	if (config_.downscale <= 1 || small.empty()) {
		subtract(bgr, rate);
		// Shadows (127) are not foreground.
		cv::threshold(raw_, foreground, 200, 255, cv::THRESH_BINARY);
		return;
	}
	cv::resize(bgr, small_, small, 0, 0, cv::INTER_AREA);
	subtract(small_, rate);
	cv::threshold(raw_, small_foreground_, 200, 255, cv::THRESH_BINARY);
	cv::resize(small_foreground_, foreground, bgr.size(), 0, 0, cv::INTER_NEAREST);
}

} // namespace handtrack
