// The convex hull of a cluster's row extremes without touching the heap: the tracker's
// replacement for cv::convexHull, which takes work buffers from the heap once a set has
// more than about 130 points (a cluster over 65 rows). The result is OpenCV's point for
// point, in its order, so the hull's fill (src/mask_fill) keeps the reference pipeline's
// pixels (tests/convex_hull_test.cpp compares them on random sets and real clusters).
#pragma once

#include <opencv2/core.hpp>

#include <span>
#include <vector>

namespace handtrack
{

// cv::convexHull(points, hull) with its defaults (counter-clockwise flag off, points
// returned) for points in row order: y ascending, x ascending within a row, no point twice
// (a cluster's first and last pixel of each row are). Nothing grows if hull has capacity
// for points.size() points and work for 2 * points.size() indices. False, with hull
// untouched, when the points are not in that order.
bool convex_hull_of_rows(std::span<const cv::Point> points, std::vector<cv::Point> &hull,
			 std::vector<int> &work);

} // namespace handtrack
