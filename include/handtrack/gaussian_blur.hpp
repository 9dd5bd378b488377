// cv::GaussianBlur(src, dst, ksize, sigma_x, sigma_y, BORDER_REPLICATE | BORDER_ISOLATED) of a
// grey image, bit for bit, without the heap once its buffers are sized.
//
// Why: the hand features blur each crop before shrinking it, and the hand detector's model was
// trained on cv::GaussianBlur's pixels, so a replacement must give the very same bytes; but
// cv::GaussianBlur builds its kernels (std::vector) and its row buffers on the heap on every
// call. OpenCV 4.6 takes a fixed-point path for 8-bit sources that is exact by design: the
// taps are doubles rounded to 8 fraction bits with error diffusion so that they sum to 256,
// the rows are filtered into 8-fraction-bit integers without loss, and the columns into
// 16-fraction-bit integers, rounded half up to bytes. This class does the same integer sums.
//
// Input: CV_8UC1 (a view too; pixels outside the view are never read), odd kernel sides of
// 1 to kMaxTaps, and a positive sigma for each side longer than 1 (sigma_y <= 0 takes
// sigma_x, as OpenCV does). Output: a view of this object's buffer, src's size.
// State: the buffers (grown, once, for a larger source) and the last two kernels; one object
// per thread. Cost: per pixel, about (kx + 1) / 2 + (ky + 1) / 2 multiply-adds, which the
// compiler vectorises (a 200x200 crop at 25x25 taps: 170 us on the x86-64 build machine,
// cv::GaussianBlur 310 us); per new (n, sigma), n / 2 calls of std::exp. No heap after the
// buffers are sized.
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>
#include <vector>

namespace handtrack
{

class ExactGaussianBlur
{
public:
	// Longer kernels are refused: sigma up to about 21, far past any crop's.
	static constexpr int kMaxTaps = 129;

	explicit ExactGaussianBlur(cv::Size max_src = cv::Size());
	void reserve(cv::Size max_src);

	// dst becomes a view of this object's output buffer, src's size, valid until the next
	// call (src may be that buffer: it is read whole before any of it is written). Returns
	// false, touching nothing, for a src that is empty or not CV_8UC1, a side of ksize that is
	// even, below 1 or above kMaxTaps, or a side longer than 1 without a positive sigma
	// (OpenCV's fixed tables and sigma formula for sigma 0 are not reproduced).
	bool blur(const cv::Mat &src, cv::Mat &dst, cv::Size ksize, double sigma_x, double sigma_y);

	// cv::getGaussianKernel(n, sigma, CV_64F)'s values into out[0, n), to about 1e-13 of
	// each, not bit for bit: the same double operations in the same order, but std::exp
	// where OpenCV has its software exp, which is some ulps off the correctly rounded value.
	// False for an n the blur refuses, or n > 1 and sigma <= 0.
	static bool kernel(int n, double sigma, double *out);
	// The 8-fraction-bit taps cv::GaussianBlur filters 8-bit images with; they sum to 256.
	// Those differences do not reach them: a tap would change only if its scaled value lay
	// within about 1e-11 of a rounding boundary, and over the hand features' sigmas the
	// nearest is 2e-8 away (tests/gaussian_blur_test.cpp compares the taps with OpenCV's).
	static bool fixed_kernel(int n, double sigma, std::uint16_t *taps);

private:
	struct Taps {
		int n = 0;
		double sigma = 0.0;
		std::uint16_t v[kMaxTaps] = {};
	};
	const Taps &taps(Taps &cache, int n, double sigma);

	cv::Size max_src_;
	Taps x_, y_;
	std::vector<std::uint8_t> padded_; // one source row, replicated past each end
	std::vector<std::uint16_t> rows_;  // the horizontal pass, 8 fraction bits
	std::vector<std::uint32_t> sums_;  // one output row's column sums, 16 fraction bits
	std::vector<std::uint8_t> out_;
};

} // namespace handtrack
