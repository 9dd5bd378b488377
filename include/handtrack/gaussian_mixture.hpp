// Zivkovic's adaptive Gaussian mixture background model (Zivkovic, "Improved adaptive
// Gaussian mixture model for background subtraction", ICPR 2004; Zivkovic and van der
// Heijden, Pattern Recognition Letters 27, 2006), the fast kernels' MOG2. It computes what
// OpenCV 4.6's BackgroundSubtractorMOG2 computes, in the same float operations in the same
// order, so that its masks are OpenCV's bit for bit (tests/gaussian_mixture_test.cpp, on
// real clips); unlike OpenCV's it takes all its memory at construction and splits rows
// across a RowPool, so a frame touches no heap.
//
// Per pixel: up to five modes (weight, variance, BGR mean), sorted by weight. A pixel fits
// the first mode within var_threshold_gen variances (updating it by the learning rate);
// it is background when a mode within var_threshold variances is reached before the
// weights add up to background_ratio. Prune: weights below the complexity prior fall out.
//
// Cost: one pass over the frame and over the modes in use; no heap. The SIMD kernels
// (src/simd/mixture_kernel.hpp) do 8 (AVX2) or 4 (SSE2, aarch64 NEON) neighbouring pixels
// at a time (a vector goes through as many modes as its busiest pixel uses); so that one
// load fetches a field of a mode for all of them, the model is kept in groups of 8 pixels
// along a row, field by field (src/simd/mixture.hpp).
// A row's last width % 8 pixels, and every pixel on Isa::Scalar and on 32-bit ARM, go
// through the scalar code, which the kernels match bit for bit in masks and model (the
// tests compare both on real clips, NaN included: a fitted mode of weight 0 at rate 0
// divides 0 by 0, as in OpenCV). At 320x240 on real frames AVX2 runs 2.5x as fast as the
// scalar code, SSE2 1.4x (handtrack_bench mixture/, docs/results/performance.md).
#pragma once

#include "handtrack/lbp.hpp"
#include "handtrack/row_pool.hpp"

#include <opencv2/core.hpp>

#include <cstdint>
#include <span>
#include <vector>

namespace handtrack
{

namespace simd
{
struct MixtureRow;
}

struct GaussianMixtureParams {
	// OpenCV's defaults (createBackgroundSubtractorMOG2 and its setters).
	int history = 500;
	float var_threshold = 16.0f; // Tb: the squared Mahalanobis distance for background
	bool detect_shadows = true;
	int mixtures = 5;
	float background_ratio = 0.9f;  // TB
	float var_threshold_gen = 9.0f; // Tg: the distance for fitting a mode
	float var_init = 15.0f, var_min = 4.0f, var_max = 75.0f;
	float complexity_reduction = 0.05f; // cT
	float shadow_threshold = 0.5f;      // tau: how much darker a shadow may be
	std::uint8_t shadow_value = 127;
};

class GaussianMixtureBackground
{
public:
	// The model is made for frames up to max_size; pool (may be null) runs the rows; isa
	// picks the row kernel (Isa::Scalar: the scalar code alone), and must be available
	// (isa_available(), else std::invalid_argument).
	GaussianMixtureBackground(const GaussianMixtureParams &params, cv::Size max_size,
				  RowPool *pool, Isa isa = best_isa());
	// bgr: CV_8UC3. mask: CV_8U, 0 background, 255 foreground, shadow_value shadow.
	// rate: the learning rate, or negative for OpenCV's automatic 1 / min(2 n, history).
	// The first frame, and a frame of another size, start the model afresh (a larger one
	// than max_size reallocates it).
	void apply(const cv::Mat &bgr, cv::Mat &mask, double rate);
	void reset() { frames_ = 0; }
	Isa isa() const { return isa_; }
	// The model of the current frame size, in the layout of src/simd/mixture.hpp, and the
	// modes in use per pixel (ceil(width / 8) * 8 bytes a row): for tests that compare
	// kernels bit for bit.
	std::span<const float> model() const;
	std::span<const std::uint8_t> modes_in_use() const;

private:
	struct Frame; // one call's arguments, for the row bands
	void start(cv::Size size);
	void rows(const Frame &f, int band, int begin, int end);
	void pixel(const Frame &f, const float *data, float *px, std::uint8_t &used,
		   uchar &out) const;
	static bool is_shadow(const float *data, int modes, const float *px, float tb, float ratio,
			      float tau);
	int groups(int cols) const;

	GaussianMixtureParams p_;
	RowPool *pool_;
	Isa isa_;
	int (*kernel_)(const simd::MixtureRow &) = nullptr; // null: the scalar code
	cv::Size max_size_, size_;
	long frames_ = 0;
	std::vector<float> model_;       // groups of 8 pixels x mixtures x 5 fields x 8
	std::vector<std::uint8_t> used_; // modes in use per pixel, rows padded to the groups
	std::vector<float> row_buffers_; // a float row per band
};

} // namespace handtrack
