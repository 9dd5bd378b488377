// Shrinking a frame by a whole factor without touching the heap: the mean of each
// factor x factor block, rounded as cv::resize's INTER_AREA rounds at a whole factor
// (half up at 2, half to even otherwise), which allocates its offset tables on every
// call. tests/downscale_test.cpp compares the two on real frames.
#pragma once

#include "handtrack/row_pool.hpp"

#include <opencv2/core.hpp>

namespace handtrack
{

// src: CV_8UC1 or CV_8UC3, its width and height multiples of factor (1 to 64). dst is
// made (src.cols / factor) x (src.rows / factor); pool, when given, runs bands of its rows.
// Returns false, touching nothing, otherwise. Factor 2 runs on vectors where the build has
// them (SSE2, NEON on arm64); scalar_only takes the scalar loop, the tests' oracle for them.
bool area_downscale(const cv::Mat &src, int factor, cv::Mat &dst, RowPool *pool = nullptr,
		    bool scalar_only = false);

// The whole factor that maps width from onto width to, with the height following
// (as the tracker's processing_width does), or 0 when there is none.
int whole_factor(cv::Size from, int to_width);

} // namespace handtrack
