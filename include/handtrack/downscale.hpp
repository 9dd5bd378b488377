// Shrinking a frame by a whole factor without touching the heap: the mean of each
// factor x factor block, rounded as cv::resize's INTER_AREA rounds at a whole factor
// (half up at 2, half to even otherwise), which allocates its offset tables on every
// call. tests/downscale_test.cpp compares the two on real frames.
#pragma once

#include "handtrack/row_pool.hpp"

#include <opencv2/core.hpp>

#include <vector>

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

// cv::resize(src, dst, dsize, fx, fy, INTER_AREA) of a grey image onto a smaller one, bit
// for bit, for any scale, without the heap: OpenCV builds its tables of source spans and
// weights on every call (two buffers and a thread-pool task). Each output pixel is the mean
// of the source area it covers, the pixels cut by its edges weighted by the part covered; the
// same float weights, sums in the same order and the same rounding as OpenCV 4.6. Its
// buffers are sized for sources up to the size reserved, and grow (once) for a larger one.
class AreaResize
{
public:
	explicit AreaResize(cv::Size max_src = cv::Size());
	void reserve(cv::Size max_src);

	// src: CV_8UC1 (a view too). dsize 0x0: the size
	// cv::resize computes from fx and fy. Each side of dsize must be at most src's. dst
	// becomes a view of this object's output buffer, valid until the next call. Returns
	// false, touching nothing, otherwise, and for a whole scale whose source sides are not
	// multiples of it (OpenCV's separate block-mean path for those; rare).
	bool resize(const cv::Mat &src, cv::Size dsize, double fx, double fy, cv::Mat &dst);

private:
	struct Weight {
		int to, from; // destination and source index
		float alpha;  // the part of the destination cell that source index covers
	};
	// OpenCV's tables for one axis; the number of entries.
	static int weights(int src_size, int dst_size, double scale, Weight *out);

	cv::Size max_src_;
	std::vector<Weight> x_, y_;
	std::vector<float> row_, sum_;
	cv::Mat out_;
};

} // namespace handtrack
