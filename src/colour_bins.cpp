#include "handtrack/colour_bins.hpp"

#include <algorithm>
#include <array>
#include <cstring>
#include <stdexcept>

// What OpenCV 4.6 computes for 8-bit input (imgproc; tests/colour_bins_test.cpp
// checks all 2^24 colours against cv::cvtColor):
//
// COLOR_BGR2GRAY, Q15 fixed point with rounding:
//	grey = (3735 B + 19235 G + 9798 R + 2^14) >> 15
// (OpenCV 4's RGB2Gray<uchar>. The Q14 weights 1868, 9617, 4899 of OpenCV 3
// and of much that is written about it differ on 43,864 of the 2^24 colours.)
//
// COLOR_BGR2HSV, H over 0..180: Q12 fixed point with two division tables,
//	sdiv[i] = round((255 << 12) / i), hdiv[i] = round((180 << 12) / (6 i)),
//	sdiv[0] = hdiv[0] = 0:
//	V = max(B, G, R), diff = V - min(B, G, R)
//	S = (diff sdiv[V] + 2^11) >> 12
//	num = G - B if V == R, else B - R + 2 diff if V == G, else R - G + 4 diff
//	H = (num hdiv[diff] + 2^11) >> 12 (an arithmetic shift), + 180 if negative
// The tables' rounding makes S and H differ from round(255 diff / V) and
// round(30 num / diff) for some colours, so both are reproduced exactly.

namespace handtrack
{

// The SIMD kernels (src/simd/colour_*.cpp, one generic source compiled per
// ISA): grey and bins of one row of cols >= kKernelMinCols pixels, and (AVX2
// only) one row of back-projection. Raw pointers and ints, as for LBP
// (lbp.cpp), so that the ISA-compiled files use no inline function of
// OpenCV's core.
namespace simd
{
#define HANDTRACK_COLOUR_ROW(isa)                                                                  \
	void colour_row_##isa(const std::uint8_t *bgr, std::uint8_t *grey, std::uint16_t *bins,    \
			      int cols, const std::int32_t *sdiv, const std::int32_t *hdiv,        \
			      int hue_bins, int sat_bins, int min_value, int min_saturation);
#if defined(HANDTRACK_COLOUR_SSE2)
HANDTRACK_COLOUR_ROW(sse2)
#endif
#if defined(HANDTRACK_COLOUR_AVX2)
HANDTRACK_COLOUR_ROW(avx2)
void back_project_row_avx2(const std::uint16_t *bins, const std::int32_t *table, int size,
			   std::uint8_t *prob, int cols);
#endif
#if defined(HANDTRACK_COLOUR_NEON)
HANDTRACK_COLOUR_ROW(neon)
#endif
#undef HANDTRACK_COLOUR_ROW
} // namespace simd

// isa_available() reports the LBP kernels; the colour kernels are built by the
// same CMake blocks, and this keeps the two in step.
#if defined(HANDTRACK_LBP_SSE2) != defined(HANDTRACK_COLOUR_SSE2) ||                               \
	defined(HANDTRACK_LBP_AVX2) != defined(HANDTRACK_COLOUR_AVX2) ||                           \
	defined(HANDTRACK_LBP_NEON) != defined(HANDTRACK_COLOUR_NEON)
#error "the colour kernels must be built for exactly the ISAs of the LBP kernels"
#endif

namespace
{

// kMinCols of src/simd/colour_kernel.hpp.
constexpr int kKernelMinCols = 64;
// v_uint8::nlanes of the AVX2 build: narrower rows are back-projected in scalar.
constexpr int kAvx2Lanes = 32;

// Interleaved histograms: along a run of equal bins (a flat wall) each
// increment of a single counter waits for the previous one's store; four
// copies cut the 320x240 histogram of a real frame from 117 to 61 us (eight:
// 57 us). Above kMaxInterleavedBins, zeroing and summing the copies costs more
// than that.
constexpr int kInterleaved = 4;
constexpr int kMaxInterleavedBins = 4096;

struct HsvTables {
	std::array<std::int32_t, 256> sdiv{}, hdiv{};
};

const HsvTables &hsv_tables()
{
	static const HsvTables tables = [] {
		HsvTables t;
		for (int i = 1; i < 256; ++i) {
			t.sdiv[i] = cv::saturate_cast<int>((255 << 12) / (1.0 * i));
			t.hdiv[i] = cv::saturate_cast<int>((180 << 12) / (6.0 * i));
		}
		return t;
	}();
	return tables;
}

void check_binning(const SkinBinning &b)
{
	if (b.hue_bins < 1 || b.hue_bins > 180 || b.sat_bins < 1 || b.sat_bins > 256 ||
	    b.min_value < 0 || b.min_value > 255 || b.min_saturation < 0 || b.min_saturation > 255)
		throw std::invalid_argument("colour_bins: binning out of range (hue_bins " +
					    std::to_string(b.hue_bins) + " in 1..180, sat_bins " +
					    std::to_string(b.sat_bins) + " in 1..256, min_value " +
					    std::to_string(b.min_value) + " and min_saturation " +
					    std::to_string(b.min_saturation) + " in 0..255)");
}

void check_isa(Isa isa, const char *what)
{
	if (!isa_available(isa))
		throw std::invalid_argument(std::string(what) + ": instruction set '" +
					    std::string(to_string(isa)) +
					    "' is not available on this build or CPU");
}

// Empty when fine, else what is wrong.
std::string frame_problem(const cv::Mat &bgr, std::size_t counts, const SkinBinning &b)
{
	if (bgr.type() != CV_8UC3)
		return "the frame must be CV_8UC3 (8-bit BGR), got " + cv::typeToString(bgr.type());
	if (counts != std::size_t(b.bin_count()))
		return "counts has " + std::to_string(counts) + " entries, the binning " +
		       std::to_string(b.hue_bins) + " x " + std::to_string(b.sat_bins) + " needs " +
		       std::to_string(b.bin_count());
	return "";
}

std::uint8_t grey_of(int b, int g, int r)
{
	return static_cast<std::uint8_t>((3735 * b + 19235 * g + 9798 * r + (1 << 14)) >> 15);
}

std::uint16_t bin_of(int b, int g, int r, const HsvTables &t, const SkinBinning &binning)
{
	const int v = std::max({b, g, r});
	const int diff = v - std::min({b, g, r});
	const int s = (diff * t.sdiv[v] + (1 << 11)) >> 12;
	int num;
	if (v == r)
		num = g - b;
	else if (v == g)
		num = b - r + 2 * diff;
	else
		num = r - g + 4 * diff;
	int h = (num * t.hdiv[diff] + (1 << 11)) >> 12;
	if (h < 0)
		h += 180;
	if (v < binning.min_value || s < binning.min_saturation)
		return kGatedBin;
	const int hb = std::min(binning.hue_bins - 1, h * binning.hue_bins / 180);
	const int sb = s * binning.sat_bins / 256;
	return static_cast<std::uint16_t>(hb * binning.sat_bins + sb);
}

// The reference's row, also Isa::Scalar's.
void reference_row(const std::uint8_t *bgr, std::uint8_t *grey, std::uint16_t *bins, int cols,
		   const SkinBinning &binning)
{
	const HsvTables &t = hsv_tables();
	for (int x = 0; x < cols; ++x) {
		const int b = bgr[3 * x], g = bgr[3 * x + 1], r = bgr[3 * x + 2];
		grey[x] = grey_of(b, g, r);
		bins[x] = bin_of(b, g, r, t, binning);
	}
}

// Adds one row of bins to copies interleaved histograms of stride counters;
// kGatedBin goes to the last counter of each. With copies, stride is a power of
// two above every bin, so that bin & (stride - 1) is the bin itself, and
// kGatedBin's (all ones) the last counter: one AND, not a compare and a select.
template <int Copies>
void count_row(const std::uint16_t *bins, int cols, std::int32_t *h, int stride)
{
	const int last = stride - 1;
	int x = 0;
	if constexpr (Copies > 1)
		for (; x + Copies <= cols; x += Copies)
			for (int k = 0; k < Copies; ++k)
				++h[k * stride + (bins[x + k] & last)];
	for (; x < cols; ++x)
		++h[std::min<int>(bins[x], last)];
}

// The counters of one histogram: the bins and kGatedBin's, a power of two with copies.
int histogram_stride(int bins, int copies)
{
	int stride = bins + 1;
	if (copies > 1)
		while (stride & (stride - 1))
			stride += stride & -stride; // up to the next power of two
	return stride;
}

void check_back_project(const cv::Mat &bins, std::span<const std::uint8_t> lut, const char *what)
{
	if (bins.type() != CV_16UC1)
		throw std::invalid_argument(std::string(what) + ": bins must be CV_16UC1, got " +
					    cv::typeToString(bins.type()));
	if (lut.size() == kEveryBin) {
		if (lut.back() != 0)
			throw std::invalid_argument(std::string(what) +
						    ": a table of every 16-bit value must give "
						    "kGatedBin (its last entry) 0");
	} else if (lut.size() > kGatedBin) {
		throw std::invalid_argument(std::string(what) + ": a table of " +
					    std::to_string(lut.size()) +
					    " entries; bins index at most 65535, or a table "
					    "of all 65536 values");
	}
}

void back_project_row(const std::uint16_t *bins, std::span<const std::uint8_t> lut,
		      std::uint8_t *prob, int cols)
{
	if (lut.size() == kEveryBin) {
		// Every 16-bit value has its entry: no bound to check. Four at a time, so that
		// the loop's own count and branch are paid once per four look-ups.
		const std::uint8_t *table = lut.data();
		int x = 0;
		for (; x + 4 <= cols; x += 4) {
			const std::uint8_t p0 = table[bins[x]], p1 = table[bins[x + 1]],
					   p2 = table[bins[x + 2]], p3 = table[bins[x + 3]];
			prob[x] = p0;
			prob[x + 1] = p1;
			prob[x + 2] = p2;
			prob[x + 3] = p3;
		}
		for (; x < cols; ++x)
			prob[x] = table[bins[x]];
		return;
	}
	for (int x = 0; x < cols; ++x)
		prob[x] = bins[x] < lut.size() ? lut[bins[x]] : 0;
}

// One row of grey and bins, in the SIMD kernels' signature.
using ColourRow = void (*)(const std::uint8_t *bgr, std::uint8_t *grey, std::uint16_t *bins,
			   int cols, const std::int32_t *sdiv, const std::int32_t *hdiv,
			   int hue_bins, int sat_bins, int min_value, int min_saturation);

void scalar_row(const std::uint8_t *bgr, std::uint8_t *grey, std::uint16_t *bins, int cols,
		const std::int32_t *, const std::int32_t *, int hue_bins, int sat_bins,
		int min_value, int min_saturation)
{
	reference_row(bgr, grey, bins, cols,
		      SkinBinning{hue_bins, sat_bins, min_value, min_saturation});
}

// isa was checked available (check_isa).
ColourRow colour_row_for(Isa isa)
{
	switch (isa) {
#if defined(HANDTRACK_COLOUR_SSE2)
	case Isa::Sse2:
		return simd::colour_row_sse2;
#endif
#if defined(HANDTRACK_COLOUR_AVX2)
	case Isa::Avx2:
		return simd::colour_row_avx2;
#endif
#if defined(HANDTRACK_COLOUR_NEON)
	case Isa::Neon:
		return simd::colour_row_neon;
#endif
	default:
		return scalar_row;
	}
}

} // namespace

SkinBinning SkinBinning::from(const SkinConfig &config)
{
	return {config.hue_bins, config.sat_bins, config.min_value, config.min_saturation};
}

ColourBinner::ColourBinner(const SkinBinning &binning, cv::Size max_size)
    : binning_(binning), max_size_(max_size)
{
	check_binning(binning);
	hsv_tables();
	narrow_bgr_.assign(3 * kKernelMinCols, 0);
	narrow_grey_.assign(kKernelMinCols, 0);
	narrow_bins_.assign(kKernelMinCols, 0);
	copies_ = binning.bin_count() <= kMaxInterleavedBins ? kInterleaved : 1;
	stride_ = histogram_stride(binning.bin_count(), copies_);
	histograms_.assign(std::size_t(copies_) * std::size_t(stride_), 0);
}

bool ColourBinner::convert(const cv::Mat &bgr, cv::Mat &grey, cv::Mat &bins,
			   std::span<std::int32_t> counts, Isa isa, std::string *error)
{
	check_isa(isa, "colour_bins");
	std::string problem = frame_problem(bgr, counts.size(), binning_);
	if (problem.empty() && (bgr.cols > max_size_.width || bgr.rows > max_size_.height))
		problem = "the frame is " + std::to_string(bgr.cols) + "x" +
			  std::to_string(bgr.rows) + ", larger than the binner's maximum " +
			  std::to_string(max_size_.width) + "x" + std::to_string(max_size_.height);
	if (!problem.empty()) {
		if (error)
			*error = "colour_bins: " + problem;
		return false;
	}

	grey.create(bgr.size(), CV_8UC1);
	bins.create(bgr.size(), CV_16UC1);
	const int n = binning_.bin_count(), stride = stride_, cols = bgr.cols;
	const SkinBinning &b = binning_;
	const HsvTables &t = hsv_tables();
	const ColourRow row = colour_row_for(isa);
	std::fill(histograms_.begin(), histograms_.end(), 0);
	for (int y = 0; y < bgr.rows; ++y) {
		const std::uint8_t *src = bgr.ptr<std::uint8_t>(y);
		std::uint8_t *g = grey.ptr<std::uint8_t>(y);
		std::uint16_t *out = bins.ptr<std::uint16_t>(y);
		const bool narrow = isa != Isa::Scalar && cols < kKernelMinCols;
		if (narrow) {
			std::memcpy(narrow_bgr_.data(), src, std::size_t(3) * cols);
			src = narrow_bgr_.data();
			g = narrow_grey_.data();
			out = narrow_bins_.data();
		}
		const int run = narrow ? kKernelMinCols : cols;
		row(src, g, out, run, t.sdiv.data(), t.hdiv.data(), b.hue_bins, b.sat_bins,
		    b.min_value, b.min_saturation);
		if (narrow) {
			std::memcpy(grey.ptr<std::uint8_t>(y), g, cols);
			std::memcpy(bins.ptr<std::uint16_t>(y), out, sizeof(std::uint16_t) * cols);
		}
		// The row's bins are still in L1.
		if (copies_ == kInterleaved)
			count_row<kInterleaved>(out, cols, histograms_.data(), stride);
		else
			count_row<1>(out, cols, histograms_.data(), stride);
	}
	for (int i = 0; i < n; ++i) {
		std::int32_t sum = 0;
		for (int k = 0; k < copies_; ++k)
			sum += histograms_[std::size_t(k) * stride + i];
		counts[i] = sum;
	}
	return true;
}

void back_project(const cv::Mat &bins, std::span<const std::uint8_t> lut, cv::Mat &prob, Isa isa)
{
	check_back_project(bins, lut, "back_project");
	check_isa(isa, "back_project");
	prob.create(bins.size(), CV_8UC1);
#if defined(HANDTRACK_COLOUR_AVX2)
	if (isa == Isa::Avx2 && bins.cols >= kAvx2Lanes && lut.size() < kEveryBin) {
		// v_lut gathers 32-bit entries; the extra last one is what gated
		// and out-of-range bins are clamped to.
		thread_local std::vector<std::int32_t> table;
		table.resize(lut.size() + 1);
		std::copy(lut.begin(), lut.end(), table.begin());
		table.back() = 0;
		for (int y = 0; y < bins.rows; ++y)
			simd::back_project_row_avx2(bins.ptr<std::uint16_t>(y), table.data(),
						    int(lut.size()), prob.ptr<std::uint8_t>(y),
						    bins.cols);
		return;
	}
#endif
	// SSE2 and NEON have no gather: v_lut's lane-by-lane loads are slower
	// than this loop.
	for (int y = 0; y < bins.rows; ++y)
		back_project_row(bins.ptr<std::uint16_t>(y), lut, prob.ptr<std::uint8_t>(y),
				 bins.cols);
}

void back_project(const cv::Mat &bins, const std::uint8_t *lut, cv::Mat &prob, Isa isa)
{
	check_back_project(bins, {}, "back_project");
	check_isa(isa, "back_project");
	prob.create(bins.size(), CV_8UC1);
	for (int y = 0; y < bins.rows; ++y) {
		const std::uint16_t *b = bins.ptr<std::uint16_t>(y);
		std::uint8_t *p = prob.ptr<std::uint8_t>(y);
		for (int x = 0; x < bins.cols; ++x)
			p[x] = b[x] == kGatedBin ? 0 : lut[b[x]];
	}
}

void grey_of_bgr(const cv::Mat &bgr, cv::Mat &grey)
{
	if (bgr.type() != CV_8UC3 || grey.type() != CV_8UC1 || grey.size() != bgr.size())
		throw std::invalid_argument(
			"grey_of_bgr: a CV_8UC3 image and a CV_8UC1 one of its size");
	for (int y = 0; y < bgr.rows; ++y) {
		const std::uint8_t *in = bgr.ptr<std::uint8_t>(y);
		std::uint8_t *out = grey.ptr<std::uint8_t>(y);
		for (int x = 0; x < bgr.cols; ++x, in += 3)
			out[x] = grey_of(in[0], in[1], in[2]);
	}
}

void colour_bins_reference(const cv::Mat &bgr, const SkinBinning &binning, cv::Mat &grey,
			   cv::Mat &bins, std::span<std::int32_t> counts)
{
	check_binning(binning);
	const std::string problem = frame_problem(bgr, counts.size(), binning);
	if (!problem.empty())
		throw std::invalid_argument("colour_bins_reference: " + problem);
	grey.create(bgr.size(), CV_8UC1);
	bins.create(bgr.size(), CV_16UC1);
	std::fill(counts.begin(), counts.end(), 0);
	for (int y = 0; y < bgr.rows; ++y) {
		std::uint16_t *b = bins.ptr<std::uint16_t>(y);
		reference_row(bgr.ptr<std::uint8_t>(y), grey.ptr<std::uint8_t>(y), b, bgr.cols,
			      binning);
		for (int x = 0; x < bgr.cols; ++x)
			if (b[x] != kGatedBin)
				++counts[b[x]];
	}
}

void back_project_reference(const cv::Mat &bins, std::span<const std::uint8_t> lut, cv::Mat &prob)
{
	check_back_project(bins, lut, "back_project_reference");
	prob.create(bins.size(), CV_8UC1);
	for (int y = 0; y < bins.rows; ++y)
		back_project_row(bins.ptr<std::uint16_t>(y), lut, prob.ptr<std::uint8_t>(y),
				 bins.cols);
}

} // namespace handtrack
