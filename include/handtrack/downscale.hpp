// Shrinking a frame by a whole factor without touching the heap: the mean of each
// factor x factor block, rounded as cv::resize's INTER_AREA rounds at a whole factor
// (half up at 2, half to even otherwise), which allocates its offset tables on every
// call. tests/downscale_test.cpp compares the two on real frames.
#pragma once

#include "handtrack/lbp.hpp" // Isa
#include "handtrack/row_pool.hpp"

#include <opencv2/core.hpp>

#include <vector>

namespace handtrack
{

// src: CV_8UC1 or CV_8UC3, its width and height multiples of factor (1 to 64). dst is
// made (src.cols / factor) x (src.rows / factor); pool, when given, runs bands of its rows.
// Returns false, touching nothing, otherwise. Factor 2 runs on isa's vectors: AVX2's, or the
// baseline's (SSE2, NEON on arm64) for any other but Isa::Scalar, which takes the scalar
// loop, the tests' oracle for them (as does 32-bit ARM, whose baseline has no vectors).
bool area_downscale(const cv::Mat &src, int factor, cv::Mat &dst, RowPool *pool = nullptr,
		    Isa isa = best_isa());

// The whole factor that maps width from onto width to, with the height following
// (as the tracker's processing_width does), or 0 when there is none.
int whole_factor(cv::Size from, int to_width);

// cv::resize(src, dst, dsize, fx, fy, INTER_AREA) of a grey or BGR image, bit for bit, for
// any scale, without the heap: OpenCV builds its tables of source spans and weights on every
// call (two buffers and a thread-pool task). Three cases, as OpenCV has them:
// - shrinking on both axes: each output pixel is the mean of the source area it covers, the
//   pixels cut by its edges weighted by the part covered (the same float weights, sums in the
//   same order and the same rounding as OpenCV 4.6);
// - a whole factor on both axes: the block mean, rounded as OpenCV rounds it;
// - enlarging on either axis: OpenCV emulates the area there by bilinear interpolation whose
//   weight is the part of the output cell past a source pixel's edge, in 11-bit fixed point,
//   its vertical pass rounding as its vector loop does (the scalar tail copies it).
// Its buffers are sized for the sizes reserved, and grow (once) for larger ones.
class AreaResize
{
public:
	explicit AreaResize(cv::Size max_src = cv::Size(), cv::Size max_dst = cv::Size(),
			    int channels = 1);
	// Buffers for sources and destinations up to these sizes, of 1 or 3 channels.
	void reserve(cv::Size max_src, cv::Size max_dst = cv::Size(), int channels = 1);

	// src: CV_8UC1 or CV_8UC3 (a view too). dsize 0x0: the size cv::resize computes from
	// fx and fy. dst becomes a view of this object's output buffer, valid until the next
	// call. Returns false, touching nothing, otherwise, and for a whole scale whose source
	// sides are not multiples of it (OpenCV's separate partial-block path; only reachable
	// through fx and fy).
	bool resize(const cv::Mat &src, cv::Size dsize, double fx, double fy, cv::Mat &dst);

private:
	struct Weight {
		int to, from; // destination and source index
		float alpha;  // the part of the destination cell that source index covers
	};
	// OpenCV's tables for one axis when shrinking; the number of entries.
	static int weights(int src_size, int dst_size, double scale, Weight *out);
	void shrink(const cv::Mat &src, cv::Mat &dst, double scale_x, double scale_y);
	// One source row through shrink()'s horizontal pass (the taps in tap_*).
	template <int Channels> void shrink_row(const uchar *in, int width, float *row) const;
	// inv_x, inv_y: the scales as given (or as the sizes make them); scale_x, scale_y their
	// inverses, both as OpenCV uses them.
	void enlarge(const cv::Mat &src, cv::Mat &dst, double scale_x, double scale_y, double inv_x,
		     double inv_y);
	// One source row through the horizontal pass of enlarge(), into 2048-scaled ints; from
	// column limit on, the last source pixel alone.
	void enlarge_row(const uchar *in, int channels, int width, int limit, int *out) const;

	cv::Size max_src_, max_dst_;
	int channels_ = 1;
	std::vector<Weight> x_, y_;
	// shrink(): x_ as its row loop reads it, per tap and per destination column.
	std::vector<int> tap_from_, tap_end_;
	std::vector<float> tap_alpha_;
	std::vector<float> row_, sum_;
	// enlarge(): per output column its source column and two weights, per output row the
	// same, and the horizontal pass of the two source rows in use.
	std::vector<int> column_, line_, taps_;
	std::vector<short> column_weight_, line_weight_;
	cv::Mat out_;
};

} // namespace handtrack
