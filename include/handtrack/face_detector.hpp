// Stage 1: face. Input: BGR frame. Output: the face box, if any.
// State: the cascade, the last face, frames since it was seen.
// Cost: one Viola-Jones pass every detect_interval frames (the dominant cost
// at full size, so the default preset runs it downscaled and less often).
#pragma once

#include "handtrack/config.hpp"

#include <opencv2/core.hpp>
#include <opencv2/objdetect.hpp>

#include <optional>
#include <string>

namespace handtrack
{

class FaceDetector
{
public:
	explicit FaceDetector(const FaceConfig &config);
	// False (with *error) when the cascade file cannot be loaded.
	bool load(std::string *error);

	struct Result {
		std::optional<cv::Rect> face; // the face to use this frame
		bool detected = false;        // true when the cascade itself found it now
	};
	Result process(const cv::Mat &bgr, const cv::Mat &grey);
	void reset();

private:
	std::optional<cv::Rect> detect(const cv::Mat &grey);
	bool plausible(const cv::Rect &face) const;

	FaceConfig config_;
	cv::CascadeClassifier cascade_;
	std::optional<cv::Rect> last_;
	std::vector<cv::Rect> faces_;
	long frame_ = 0;
	long since_seen_ = 0;
	int frame_height_ = 0;
	cv::Mat small_;
};

} // namespace handtrack
