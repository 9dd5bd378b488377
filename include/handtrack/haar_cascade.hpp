// A Viola-Jones detector for OpenCV's stump-based Haar cascades (the face stage's
// haarcascade_frontalface_default.xml) that gives the rectangles of
// cv::CascadeClassifier::detectMultiScale(grey, out, scale_factor, min_neighbors, 0,
// min_size, max_size) of OpenCV 4.6 exactly, without its heap traffic: OpenCV resizes into
// new buffers per scale, grows its candidate and grouping vectors and starts thread-pool
// tasks on every call (about 26 allocations a frame); here every buffer is sized once, for
// the largest image seen, and a later call on an image no larger allocates nothing.
//
// Exact because each step is OpenCV's arithmetic: the same scale list (float factors, the
// nearest size when none fits min/max), the bilinear resize of INTER_LINEAR_EXACT in 8.8
// fixed point, 32-bit integral images (the squares wrap modulo 2^32 as OpenCV's int
// sums do; a window's difference is exact), the variance gate on the 22x22 inner
// rectangle, float feature sums and stump thresholds, double stage sums, the same window
// steps and skip, then groupRectangles' partition, rounding and inner-rectangle filter.
// tests/haar_cascade_test.cpp compares the rectangles with OpenCV's on real frames.
//
// One object is not safe to call from two threads at once (it keeps its scratch).
#pragma once

#include "handtrack/row_pool.hpp"

#include <opencv2/core.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace handtrack
{

class HaarCascade
{
public:
	// False (with *error) when the file cannot be read or holds something other than a
	// BOOST cascade of HAAR stumps without tilted features.
	bool load(const std::string &path, std::string *error = nullptr);
	bool empty() const { return stages_.empty(); }
	cv::Size window() const { return window_; }

	// Whether this build and CPU run the stumps eight windows at a time (AVX2 on x86-64,
	// NEON on AArch64; not 32-bit ARM); use_simd false keeps the scalar loop (the same
	// rectangles; for the tests).
	static bool simd_available();
	void use_simd(bool on) { simd_ = on && simd_available(); }

	// Sizes the scratch for grey images up to max_size (detect grows it when needed).
	void reserve(cv::Size max_size);

	// grey: CV_8UC1, a view of a larger Mat too. max_size 0x0: the image's size. The order
	// of the rectangles is OpenCV's with one thread (cv::setNumThreads(1)); with more, its
	// order varies and only the set is the same. pool: its bands take the scales, each the
	// next not yet taken, and the rectangles come out in the same order.
	void detect(const cv::Mat &grey, std::vector<cv::Rect> &out, double scale_factor,
		    int min_neighbors, cv::Size min_size = cv::Size(),
		    cv::Size max_size = cv::Size(), RowPool *pool = nullptr);

	// A stump with its feature's rectangles as offsets into the integral image (rows of
	// stride_), in stump order: one stream through memory per window. Public for the
	// vector kernels (src/simd/haar_avx2.cpp, src/simd/haar_neon.cpp).
	struct Node {
		int o[3][4];
		float weight[3];
		float threshold, left, right;
		bool three; // a third rectangle (weight not 0)
		// The same corners as indices into the stage's list of distinct corners: the
		// vector kernels may take each of a window's corners once per stage, not once per
		// rectangle that has it.
		std::uint16_t c[3][4];
	};
	// The most distinct corners a stage may have for the vector kernels to take them once
	// (a 24x24 window has 625 corner positions); a stage with more reads them by rectangle.
	static constexpr int max_shared_corners = 640;

private:
	struct Stump {
		int feature;
		float threshold, left, right;
	};
	struct Stage {
		int first, count;
		float threshold;
		// Its distinct corners in stage_corners_ (positions) and corner_offsets_; shared:
		// whether the vector kernels take them once per window (when they are few enough
		// against the corners its rectangles name for the saving to outweigh the stores).
		int corner_first = 0, corner_count = 0;
		bool shared = false;
	};
	struct Feature {
		cv::Rect rect[3];
		float weight[3];
	};

	void set_stride(int stride);
	void list_stage_corners(); // at load: the stages' distinct corners and the nodes' c

	// What one thread needs to scan a scale: its image, integral images and windows. A
	// RowPool run gives each of its bands one, and a band takes scale after scale.
	struct Worker {
		std::vector<std::uint8_t> scaled;
		std::vector<std::uint16_t> rows;
		std::vector<int> x_offset, x_coeff;
		std::vector<std::int32_t> sum;
		std::vector<std::uint32_t> sq;
		std::vector<float> norm_row;        // a row of windows' 1/sigma
		std::vector<std::uint8_t> gate_row; // whether the variance gate lets them in
		// The windows of a scale still in the cascade: integral-image offset, 1/sigma;
		// and whether each passes the stage at hand.
		std::vector<int> live_offset;
		std::vector<float> live_norm;
		std::vector<std::uint8_t> pass;
		std::vector<cv::Rect> found; // its scales' windows that pass, scale after scale
	};
	// A scale to scan: its factor, image size and the rows of windows OpenCV scans; once
	// scanned, where its windows lie in which worker's found.
	struct Scale {
		float factor;
		cv::Size size;
		int row_end;
		int worker;
		std::size_t first, count;
	};
	void size_worker(Worker &w) const;
	void scan_scale(Worker &w, const cv::Mat &grey, Scale &scale) const;
	void integral_row(const std::uint8_t *p, int w, const std::int32_t *sum_above,
			  const std::uint32_t *sq_above, std::int32_t *sum_row,
			  std::uint32_t *sq_row) const;
	void gate_row(const std::int32_t *sum_row, const std::uint32_t *sq_row, int step,
		      float *norm, std::uint8_t *gate, std::size_t n) const;
	// pass[j]: whether window j of n passes the stage, for a row of windows (window j at
	// row + j * step, step 1 or 2), or for windows at sum + offset[j] (offsets increasing,
	// step apart along a row or more).
	void stage_row(const std::int32_t *row, int step, const float *norm, std::uint8_t *pass,
		       std::size_t n, const Stage &stage) const;
	void stage_over(const std::int32_t *sum, const int *offset, int step, const float *norm,
			std::uint8_t *pass, std::size_t n, const Stage &stage) const;
	std::size_t later_stages(const std::int32_t *sum, int step, int *offset, float *norm,
				 std::uint8_t *pass, std::size_t live) const;
	void group(int min_neighbors, cv::Size image, std::vector<cv::Rect> &out);

	cv::Size window_;
	bool simd_ = simd_available();
	std::vector<Stage> stages_;
	std::vector<Stump> stumps_;
	std::vector<Feature> features_;
	std::vector<Node> nodes_;
	std::vector<cv::Point> stage_corners_;
	std::vector<int> corner_offsets_;
	int norm_[4] = {}; // the variance rectangle's offsets
	double norm_area_ = 0.0;

	// Scratch.
	cv::Size capacity_;
	int stride_ = 0;
	std::size_t bound_ = 0; // candidates of every scale at the capacity (the largest seen)
	std::vector<Scale> scales_;
	std::vector<Worker> workers_;
	std::vector<cv::Rect> candidates_;
	std::vector<int> parent_, rank_, label_, count_;
	std::vector<cv::Rect> totals_;
};

// cv::resize(src, dst, size, 0, 0, cv::INTER_LINEAR_EXACT) for CV_8UC1 into dst, a buffer of
// size.area() bytes (rows packed), with rows (2 * size.width uint16) and x_offset, x_coeff
// (2 * size.width ints) as scratch; vector: the horizontal pass in this build's vector kernel
// where HaarCascade::simd_available() (else the scalar pass), the same bytes. Exposed for its
// test.
void linear_exact_resize(const cv::Mat &src, cv::Size size, std::uint8_t *dst, std::uint16_t *rows,
			 int *x_offset, int *x_coeff, bool vector = false);

} // namespace handtrack
