// Dilation, erosion, opening and closing of an 8-bit single-channel image by a structuring
// element each of whose rows is one run of ones (every cv::getStructuringElement shape:
// rectangle, ellipse, cross). The output is cv::dilate / cv::erode / cv::morphologyEx's for
// their defaults: the anchor at the element's centre, one iteration, and a border that never
// wins (tests/morphology_test.cpp checks every pixel against OpenCV).
//
// Inputs: a CV_8UC1 image. Outputs: dst, created at the image's size. State: the element's
// runs and row scratch. Cost: per row and run, a vector pass per column of a narrow run, or
// three passes over the row for a wide one (van Herk/Gil-Werman running extremes, independent
// of its width). Why not OpenCV: cv::morphologyEx
// builds a filter engine on every call, about 11 heap allocations per dilation or erosion;
// this allocates only when an image is larger than any before.
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>
#include <vector>

namespace handtrack
{

class Morphology
{
public:
	// element: CV_8U, non-zero = part of the element. valid() is false when a row is not one
	// run (or the element is empty); the operations then leave dst untouched.
	explicit Morphology(const cv::Mat &element);
	bool valid() const { return !runs_.empty(); }

	void dilate(const cv::Mat &src, cv::Mat &dst);
	void erode(const cv::Mat &src, cv::Mat &dst);
	void open(const cv::Mat &src, cv::Mat &dst);  // erode, then dilate
	void close(const cv::Mat &src, cv::Mat &dst); // dilate, then erode

private:
	// One row of the element: offsets from the anchor, dy down and [x0, x1] across.
	struct Run {
		int dy, x0, x1;
	};
	template <bool Max> void apply(const cv::Mat &src, cv::Mat &dst);
	// Into dst, made and apart from src: every run at most kDirectWidth wide, or not.
	template <bool Max> void apply_narrow(const cv::Mat &src, cv::Mat &dst);
	template <bool Max> void apply_wide(const cv::Mat &src, cv::Mat &dst);
	template <bool Max>
	void row_extreme(const std::uint8_t *row, int width, const Run &run, std::uint8_t *out);
	// Runs up to this wide take each window's extreme directly, wider ones van Herk/Gil-Werman.
	static constexpr int kDirectWidth = 16;

	std::vector<Run> runs_;
	int min_x0_ = 0, max_x1_ = 0;
	bool narrow_ = true;
	// apply_narrow's pixels of the element inside the image, for the output row at hand.
	std::vector<const std::uint8_t *> taps_;
	std::vector<int> tap_offsets_;
	std::vector<std::uint8_t> padded_, prefix_, suffix_;
	cv::Mat result_, between_; // the output when dst overlaps src; open/close's middle
};

} // namespace handtrack
