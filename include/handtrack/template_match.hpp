// Where a grey template best matches inside a grey image, by the normalised correlation
// coefficient (the score of cv::matchTemplate with TM_CCOEFF_NORMED) but without its score
// image, integral images and DFT buffers on every call. The hand tracker runs it to carry
// a hand through a merge (ALGORITHM.md, occlusion handling).
//
// Cost: (W - w + 1)(H - h + 1) w h multiply-adds of bytes in integers. The scalar path
// (Isa::Scalar, the test oracle) takes them as dot products along the template's rows; the
// vector kernels (src/simd/correlation_kernel.hpp) put one placement in each lane, two
// pixels per 16-bit multiply-add, after laying the window out as pixel pairs (4 bytes a
// pixel, W + 16 words a row). The window sums slide. All sums are exact and the score comes
// from them in double, so every ISA gives the same match to the bit. Run only on the frames
// where two hands merge.
#pragma once

#include "handtrack/lbp.hpp" // Isa

#include <opencv2/core.hpp>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

namespace handtrack
{

struct TemplateMatch {
	double score = 0.0; // -1 to 1
	cv::Point at;       // the template's top-left corner in the image
};

class TemplateMatcher
{
public:
	// Scratch for images up to max_image, made here; a larger image grows it.
	explicit TemplateMatcher(cv::Size max_image = {}) { reserve(max_image); }
	void reserve(cv::Size max_image);

	// image, templ: CV_8UC1, templ no larger than image and at most 33,000 pixels wide.
	// The first best placement in row-major order wins a tie, as cv::minMaxLoc's does. As
	// in OpenCV, a flat window scores 0 and a flat template 1 everywhere. False when the
	// sizes or types do not fit, or isa is not available.
	bool best(const cv::Mat &image, const cv::Mat &templ, TemplateMatch &out,
		  Isa isa = best_isa());

	// Every placement's cross term, the sum of image times template pixels, as CV_64F
	// (exact: below 2^53): what best() scores from, for the kernels' tests.
	bool cross_terms(const cv::Mat &image, const cv::Mat &templ, cv::Mat &out,
			 Isa isa = best_isa());

private:
	bool fits(const cv::Mat &image, const cv::Mat &templ, Isa isa) const;
	// Lays out the pairs of image and templ for a vector isa.
	void prepare(const cv::Mat &image, const cv::Mat &templ, Isa isa);
	// cross_[0, nx): the cross terms of placement row oy.
	void cross_row(const cv::Mat &image, const cv::Mat &templ, int oy, Isa isa);

	std::vector<std::int32_t> column_sum_, column_sq_; // sliding window sums
	std::vector<std::int64_t> cross_;
	// The vector kernels' pairs (made without touching their pages: only the part a
	// window uses becomes resident), their row stride and one row of band sums.
	std::unique_ptr<std::uint32_t[]> image_pairs_, templ_pairs_, band_;
	std::size_t image_pairs_size_ = 0, templ_pairs_size_ = 0;
	std::size_t stride_ = 0;
	int pairs_ = 0;
};

} // namespace handtrack
