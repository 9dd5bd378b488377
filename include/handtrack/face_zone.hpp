// The zone the face and neck occupy, derived from the face box: where skin
// belongs to the face unless it moves, and where no hand is started.
#pragma once

#include "handtrack/config.hpp"
#include "handtrack/types.hpp"

#include <opencv2/core.hpp>

namespace handtrack
{

struct FaceZone {
	Ellipse face; // alpha = half width, beta = half height, theta = 0
	cv::Rect neck;
	cv::Rect box; // the face box it was made from

	static FaceZone around(const cv::Rect &face_box, const BackgroundConfig &config);
	bool contains(double x, double y) const;
	// Sets the zone's pixels of mask (CV_8U) to 255; the fast kernels draw the ellipse
	// through handtrack/mask_fill (OpenCV's pixels, no heap).
	void draw(cv::Mat &mask, Kernels kernels) const;
};

} // namespace handtrack
