#include "handtrack/face_detector.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>

namespace handtrack {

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
	cv::Rect roi(0, 0, img->cols, config_.top_half_only ? img->rows / 2 : img->rows);
	const int min_side = std::max(12, int(config_.min_size_fraction * img->rows));
	std::vector<cv::Rect> faces;
	cascade_.detectMultiScale((*img)(roi), faces, config_.scale_factor, config_.min_neighbors, 0,
				  cv::Size(min_side, min_side));
	if (faces.empty())
		return std::nullopt;
	// The signer is the largest face in view.
	const cv::Rect best = *std::max_element(faces.begin(), faces.end(),
						[](const cv::Rect &a, const cv::Rect &b) {
							return a.area() < b.area();
						});
	const double inv = 1.0 / scale;
	return cv::Rect(cvRound(best.x * inv), cvRound(best.y * inv), cvRound(best.width * inv),
			cvRound(best.height * inv));
}

FaceDetector::Result FaceDetector::process(const cv::Mat &, const cv::Mat &grey)
{
	Result r;
	const bool run = config_.detect_interval <= 1 || frame_ % config_.detect_interval == 0 ||
			 !last_;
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
