#include "handtrack/face_detector.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

namespace handtrack
{

FaceDetector::FaceDetector(const FaceConfig &config) : config_(config) {}

bool FaceDetector::load(std::string *error)
{
	if (!cascade_.load(config_.cascade_path)) {
		if (error)
			*error = "cannot load face cascade '" + config_.cascade_path +
				 "' (Debian package opencv-data)";
		return false;
	}
	return true;
}

void FaceDetector::reset()
{
	last_.reset();
	frame_ = 0;
	since_seen_ = 0;
}

std::optional<cv::Rect> FaceDetector::detect(const cv::Mat &grey)
{
	double scale = 1.0;
	const cv::Mat *img = &grey;
	if (config_.detect_width > 0 && grey.cols > config_.detect_width) {
		scale = double(config_.detect_width) / grey.cols;
		cv::resize(grey, small_, cv::Size(), scale, scale, cv::INTER_AREA);
		img = &small_;
	}
	frame_height_ = grey.rows;
	cv::Rect roi(0, 0, img->cols, config_.top_half_only ? img->rows / 2 : img->rows);
	const int min_side = std::max(12, int(config_.min_size_fraction * img->rows));
	cascade_.detectMultiScale((*img)(roi), faces_, config_.scale_factor, config_.min_neighbors,
				  0, cv::Size(min_side, min_side));
	const double inv = 1.0 / scale;
	std::optional<cv::Rect> best;
	for (const cv::Rect &f : faces_) {
		const cv::Rect full(cvRound(f.x * inv), cvRound(f.y * inv), cvRound(f.width * inv),
				    cvRound(f.height * inv));
		if (!plausible(full))
			continue;
		// The signer is the largest plausible face in view.
		if (!best || full.area() > best->area())
			best = full;
	}
	return best;
}

bool FaceDetector::plausible(const cv::Rect &f) const
{
	if (f.y + f.height / 2.0 > config_.max_centre_height * frame_height_)
		return false;
	if (config_.max_jump_widths <= 0.0 || !last_ || since_seen_ > config_.relocate_after_frames)
		return true;
	const double jump = std::hypot(f.x + f.width / 2.0 - (last_->x + last_->width / 2.0),
				       f.y + f.height / 2.0 - (last_->y + last_->height / 2.0));
	const double size = double(f.width) / last_->width;
	return jump <= config_.max_jump_widths * last_->width && size > 0.6 && size < 1.6;
}

FaceDetector::Result FaceDetector::process(const cv::Mat &, const cv::Mat &grey)
{
	Result r;
	const bool run =
		config_.detect_interval <= 1 || frame_ % config_.detect_interval == 0 || !last_;
	++frame_;
	if (run) {
		if (auto f = detect(grey)) {
			last_ = f;
			since_seen_ = 0;
			r.face = f;
			r.detected = true;
			return r;
		}
		++since_seen_;
	} else {
		++since_seen_;
	}
	if (last_ && since_seen_ <= config_.hold_frames)
		r.face = last_;
	else if (since_seen_ > config_.hold_frames)
		last_.reset();
	return r;
}

} // namespace handtrack
