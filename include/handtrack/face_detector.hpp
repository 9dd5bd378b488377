// Stage 1: face. Input: BGR frame. Output: the face box, if any.
// State: the cascade, the last face, frames since it was seen.
// Cost: one Viola-Jones pass every detect_interval frames (the dominant cost
// at full size, so the default preset runs it downscaled and, while a face is
// known, over a region around it for sizes near its own).
#pragma once

#include "handtrack/config.hpp"
#include "handtrack/downscale.hpp"
#include "handtrack/haar_cascade.hpp"

#include <opencv2/core.hpp>
#include <opencv2/objdetect.hpp>

#include <optional>
#include <string>

namespace handtrack
{

class FaceDetector
{
public:
	// search_around_face: the fast kernels: use config.search_margin_widths, and run the
	// cascade with HaarCascade (OpenCV's rectangles without its allocations); false
	// searches the whole area every time with cv::CascadeClassifier (the reference).
	// pool: HaarCascade's scales are shared among its threads (the fast kernels; it must
	// outlive this).
	explicit FaceDetector(const FaceConfig &config, bool search_around_face = true,
			      RowPool *pool = nullptr);
	// False (with *error) when the cascade file cannot be loaded.
	bool load(std::string *error);

	struct Result {
		std::optional<cv::Rect> face; // the face to use this frame
		bool detected = false;        // true when the cascade itself found it now
	};
	Result process(const cv::Mat &bgr, const cv::Mat &grey);
	void reset();
	// Cascade runs so far over the whole area and over a region around the face.
	// While around a face, the cascade runs every local_interval frames.
	long full_searches() const { return full_searches_; }
	long local_searches() const { return local_searches_; }

private:
	std::optional<cv::Rect> detect(const cv::Mat &grey);
	bool plausible(const cv::Rect &face) const;
	bool jump_rule_holds() const;

	FaceConfig config_;
	bool search_around_face_;
	bool own_cascade_;
	RowPool *pool_;
	long full_searches_ = 0, local_searches_ = 0;
	cv::CascadeClassifier cascade_; // the reference kernels
	HaarCascade fast_cascade_;      // the fast kernels
	std::optional<cv::Rect> last_;
	std::vector<cv::Rect> faces_;
	long frame_ = 0;
	long since_seen_ = 0;
	int frame_height_ = 0;
	// src shrunk by k with INTER_AREA: AreaResize with the fast kernels, else cv::resize.
	void shrink(const cv::Mat &src, double k, AreaResize &resize, cv::Mat &dst);

	cv::Mat small_, local_;
	AreaResize small_resize_, local_resize_;
};

} // namespace handtrack
