// Filling 8-bit masks without touching the heap: the tracker's replacements for the OpenCV
// calls on its per-frame path that allocate on every call (Mat::setTo a 1 KiB scalar
// buffer, cv::fillConvexPoly and cv::ellipse their point and edge lists). The shapes are
// OpenCV's pixel for pixel: the same outline (8-connected lines; for the ellipse, the
// polygon OpenCV makes from its sine table, in 16.16 fixed point) and the same scan-line
// fill, so the fast kernels keep the reference pipeline's results bit for bit
// (tests/mask_fill_test.cpp compares them on thousands of random shapes).
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>
#include <span>

namespace handtrack
{

// Sets every pixel of a CV_8U mask to value, row by row (views and padded rows too).
void fill_mask(cv::Mat &mask, std::uint8_t value);
// Sets to 0 the pixels of mask where where is non-zero (the same size, both CV_8U).
void clear_where(cv::Mat &mask, const cv::Mat &where);
// cv::fillConvexPoly(mask, points, 255) on a CV_8U mask.
void fill_convex_polygon(cv::Mat &mask, std::span<const cv::Point> points);
// cv::ellipse(mask, centre, axes, angle_degrees, 0, 360, 255, cv::FILLED) on a CV_8U mask
// (the integer overload: a caller with a Point2d and a Size2d converts them as OpenCV does,
// cv::Point(p) and cv::Size(s)).
void fill_ellipse(cv::Mat &mask, cv::Point centre, cv::Size axes, double angle_degrees);

} // namespace handtrack
