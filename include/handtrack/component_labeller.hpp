// Unit: 8-connected components of a binary mask with each component's area,
// bounding box and raw moments, from one labelling pass (run-length labelling).
// Input: CV_8UC1 mask, nonzero = foreground, of at most the size given at
// construction; a minimum area.
// Output: a CV_32S label image of the mask's size, 0 for background and for
// components under the minimum area, the survivors numbered 1..K in raster
// order of their first pixel (topmost row, then leftmost column), or, with
// ComponentOrder::FirstBlock, of their first 2x2 block (rows and columns
// taken in pairs: the order cv::connectedComponentsWithStats gives for
// 8-connectivity in OpenCV 4.6, whose block-based scan labels two rows at a
// time); the K components in that order.
// State: scratch buffers for the worst case of the largest size (runs, their
// union-find forest, per-component sums), all allocated by the constructor;
// nothing carries over from one call to the next.
// Cost: one SIMD pass over the mask to find the runs of each row (16 or 32
// pixels a step; blocks without a transition cost one compare), union-find over
// the runs, moments per run in closed form, and one pass writing the labels.
//
// Moments are exact: they are summed as 64-bit integers and converted at the
// end, which gives bit for bit the doubles of PixelMoments::add pixel by pixel
// (every partial sum is an integer below 2^53, so no addition rounds; the
// constructor refuses sizes where that could fail).
//
// Errors: a mask of the wrong type or larger than the maximum size returns
// false with a message; asking for an ISA that is not available (isa_available)
// is a programming error and throws std::invalid_argument, as lbp() does.
#pragma once

#include "handtrack/ellipse.hpp"
#include "handtrack/lbp.hpp"

#include <opencv2/core.hpp>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace handtrack
{

enum class ComponentOrder { FirstPixel, FirstBlock };

struct Component {
	int area = 0;
	cv::Rect box;
	PixelMoments moments;
};

class ComponentLabeller
{
public:
	// Throws std::invalid_argument for a size with a negative side, or so large
	// that the moments' sums could pass 2^53.
	explicit ComponentLabeller(cv::Size max_size);

	// labels is (re)created only when its size or type differs; out is cleared
	// and refilled, and reserved for the worst case of max_size only when its
	// capacity is smaller, so neither moves across calls at one size.
	bool label(const cv::Mat &mask, int min_area, cv::Mat &labels, std::vector<Component> &out,
		   Isa isa = best_isa(), std::string *error = nullptr,
		   ComponentOrder order = ComponentOrder::FirstPixel);

	cv::Size max_size() const { return max_size_; }

private:
	using RowRuns = int (*)(const std::uint8_t *row, int cols, int *starts, int *ends);

	// Per component, the exact sums and the box's extremes (inclusive).
	struct Sums {
		std::int64_t n, sx, sy, sxx, sxy, syy;
		int x0, x1, y0, y1;
		std::int64_t first_block; // (y / 2) * width + x / 2 of its first 2x2 block
	};

	void find_runs(const cv::Mat &mask, RowRuns row_runs);
	void union_rows(int rows);
	int resolve(int rows);
	void write_labels(cv::Mat &labels);

	cv::Size max_size_;
	std::size_t max_components_ = 0;
	// The worst case's room, left uninitialised: each entry is written before it is read, and
	// pages never written are never resident (zero-filled vectors held 2 MB of the daemon's
	// resident set at 320x240, where a frame writes a few thousand runs).
	template <typename T> using Room = std::unique_ptr<T[]>;
	// Runs of row y are [row_first_[y], row_first_[y + 1]), pixels
	// [starts_[r], ends_[r]).
	std::vector<int> row_first_;
	Room<int> starts_, ends_;
	// Union-find over runs: a root is its component's first run (union keeps
	// the smaller index), so parent_[r] <= r always.
	Room<int> parent_;
	Room<int> run_component_; // component index of each run, 0..K-1
	Room<Sums> sums_;
	Room<int> final_label_;      // per component: 1..survivors, or 0
	std::vector<int> survivors_; // components kept, in output order
};

// The scalar reference and test oracle: the same labels and components, by
// breadth-first flood fill from each unlabelled pixel in raster order, moments
// by PixelMoments::add; any mask size. labels is (re)created as CV_32S of the
// mask's size. A mask that is not CV_8UC1 fails a CV_Assert.
void label_components_reference(const cv::Mat &mask, int min_area, cv::Mat &labels,
				std::vector<Component> &out);

// The labeller's run finder, one row: the runs (maximal nonzero stretches,
// [starts[i], ends[i]) left to right) of row[0, cols), into arrays with room
// for (cols + 1) / 2 runs; returns their count. Isa::Scalar is the plain loop
// every SIMD kernel matches exactly. Exposed for the tests and the benchmark.
int find_row_runs(const std::uint8_t *row, int cols, int *starts, int *ends, Isa isa);

} // namespace handtrack
