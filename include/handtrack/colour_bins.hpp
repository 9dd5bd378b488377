// Stage: colour conversion and skin binning in one pass (the front of the skin
// stage, skin_model.hpp).
// Input: a BGR CV_8UC3 frame, any size up to the binner's maximum, ROIs too.
// Output, from one pass over the frame:
// - grey, CV_8UC1: bit-exact with cv::cvtColor(COLOR_BGR2GRAY);
// - bins, CV_16UC1: hb * sat_bins + sb of each pixel's (H, S), where H, S, V
//   are bit-exact with cv::cvtColor(COLOR_BGR2HSV) (H 0..179),
//   hb = min(hue_bins - 1, H hue_bins / 180) and sb = S sat_bins / 256 (the
//   binning of SkinModel), or kGatedBin where V < min_value or
//   S < min_saturation;
// - counts: hue_bins * sat_bins int32, row-major (hb * sat_bins + sb), the
//   number of pixels in each bin; gated pixels are not counted.
// back_project() then maps bins through a table of one probability per bin:
// prob = lut[bin], 0 for kGatedBin.
// State: the scratch of a narrow row and the histogram copies, allocated by the
// constructor. Outputs are (re)allocated only when their size or type
// differs, so a caller who keeps them sees no allocation per frame. A
// ColourBinner is not for concurrent calls (shared scratch).
// Cost: one pass; the SIMD kernels convert 16 (SSE2, NEON) or 32 (AVX2) pixels
// a step straight into the output rows, then a scalar loop adds each row's
// bins to the histogram while they are in L1 (at 320x240 with AVX2, about
// 75 us of vector work and 40 us of counting). back_project is one table
// look-up per pixel, gathered 32 at a time on AVX2.
//
// The SIMD kernels (src/simd/colour_*) are built exactly where the LBP ones
// are, so isa_available() and best_isa() (lbp.hpp) apply to them too.
// Errors: convert() returns false and names the problem for a frame that is not
// CV_8UC3 or is larger than the maximum size, and for counts of the wrong
// size. An ISA that is not available, a binning out of range, bins that are
// not CV_16UC1 or a table of more than 65535 entries are programming errors
// (std::invalid_argument).
#pragma once

#include "handtrack/config.hpp"
#include "handtrack/lbp.hpp"

#include <opencv2/core.hpp>

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace handtrack
{

// The binning and gating of the skin histogram: SkinConfig's fields of the
// same names. hue_bins 1..180, sat_bins 1..256, gates 0..255.
struct SkinBinning {
	int hue_bins = 30;
	int sat_bins = 32;
	int min_value = 0;
	int min_saturation = 0;

	static SkinBinning from(const SkinConfig &config);
	int bin_count() const { return hue_bins * sat_bins; }
};

// The bin of a gated pixel, above every real one (at most 180 * 256 - 1).
constexpr std::uint16_t kGatedBin = 0xffff;
constexpr std::size_t kEveryBin = std::size_t(1) << 16;

class ColourBinner
{
public:
	// Throws std::invalid_argument for a binning out of range.
	ColourBinner(const SkinBinning &binning, cv::Size max_size);

	// grey, bins and counts (bin_count() entries, zeroed then filled) as in
	// the contract above. grey and bins must not share memory with bgr.
	bool convert(const cv::Mat &bgr, cv::Mat &grey, cv::Mat &bins,
		     std::span<std::int32_t> counts, Isa isa = best_isa(),
		     std::string *error = nullptr);

	const SkinBinning &binning() const { return binning_; }
	cv::Size max_size() const { return max_size_; }

private:
	SkinBinning binning_;
	cv::Size max_size_;
	// A row narrower than a kernel step, padded to one.
	std::vector<std::uint8_t> narrow_bgr_, narrow_grey_;
	std::vector<std::uint16_t> narrow_bins_;
	// copies_ interleaved histograms of stride_ counters each (the last takes
	// the gated pixels, so counting needs no branch).
	int copies_ = 1;
	int stride_ = 1; // counters per copy: bin_count() + 1, a power of two with copies
	std::vector<std::int32_t> histograms_;
};

// prob (CV_8UC1, the size of bins) = lut[bin] where bin < lut.size(), else 0
// (kGatedBin among them). lut: one probability per bin, row-major as counts
// (SkinModel's hue_bins x sat_bins table). The AVX2 kernel gathers from a
// widened copy of lut, kept per thread (allocated when a larger one is needed).
// A lut of kEveryBin entries (one per 16-bit value, the last, kGatedBin's, 0) is
// looked up directly, without the bound check, on every ISA (too large to widen
// per call; SkinModel passes it where there is no gather).
void back_project(const cv::Mat &bins, std::span<const std::uint8_t> lut, cv::Mat &prob,
		  Isa isa = best_isa());
// The same with a bare table that must hold an entry for every bin in bins
// other than kGatedBin. Without the table's size there is nothing to clamp a
// gather to, so this is the scalar loop on every ISA (at 320x240: 25 us
// against the span form's 16 us with AVX2).
void back_project(const cv::Mat &bins, const std::uint8_t *lut, cv::Mat &prob,
		  Isa isa = best_isa());

// cv::cvtColor(bgr, grey, COLOR_BGR2GRAY), bit for bit, into grey as it is (a CV_8UC1 Mat or
// view of bgr's size, which it never reallocates), in a scalar loop: for small regions
// (the learning stage's), where OpenCV's call would allocate.
void grey_of_bgr(const cv::Mat &bgr, cv::Mat &grey);

// The plain scalar references, the test oracle for every ISA: the same
// outputs, pixel by pixel with OpenCV's formulas (colour_bins.cpp). They throw
// std::invalid_argument where convert() would fail or throw.
void colour_bins_reference(const cv::Mat &bgr, const SkinBinning &binning, cv::Mat &grey,
			   cv::Mat &bins, std::span<std::int32_t> counts);
void back_project_reference(const cv::Mat &bins, std::span<const std::uint8_t> lut, cv::Mat &prob);

} // namespace handtrack
