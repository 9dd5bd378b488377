// The component labeller: hand-worked masks (labels, areas, boxes and moments
// counted by hand), the reference against OpenCV's connectedComponentsWithStats
// (same partition, areas, boxes, and moments summed from OpenCV's own label
// image), every ISA bit-exact with the reference on random and real skin
// masks, the run finder of every ISA against the scalar one, and buffers that
// stay put across calls.
#include "handtrack/component_labeller.hpp"

#include "test_data.hpp"

#include <gtest/gtest.h>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <algorithm>
#include <bit>
#include <climits>
#include <cstdint>
#include <iostream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

namespace
{

using handtrack::best_isa;
using handtrack::Component;
using handtrack::ComponentLabeller;
using handtrack::ComponentOrder;
using handtrack::Isa;
using handtrack::PixelMoments;

constexpr Isa kIsas[] = {Isa::Scalar, Isa::Sse2, Isa::Avx2, Isa::Neon};

// A picture of the expected labels: '.' is background, a digit the expected
// label, 'x' a foreground pixel whose component is dropped (label 0). The mask
// is every pixel that is not '.'.
struct Picture {
	cv::Mat mask, labels;
};

Picture picture(const std::vector<std::string> &rows)
{
	const int h = static_cast<int>(rows.size()), w = static_cast<int>(rows[0].size());
	Picture p{cv::Mat(h, w, CV_8UC1, cv::Scalar(0)), cv::Mat(h, w, CV_32S, cv::Scalar(0))};
	for (int y = 0; y < h; ++y) {
		for (int x = 0; x < w; ++x) {
			const char c = rows[y][x];
			if (c == '.')
				continue;
			p.mask.at<std::uint8_t>(y, x) = 255;
			if (c >= '1' && c <= '9')
				p.labels.at<int>(y, x) = c - '0';
		}
	}
	return p;
}

// A component written out: area, box, then n, sx, sy, sxx, sxy, syy.
Component component(int area, cv::Rect box, double sx, double sy, double sxx, double sxy,
		    double syy)
{
	Component c;
	c.area = area;
	c.box = box;
	c.moments.n = area;
	c.moments.sx = sx;
	c.moments.sy = sy;
	c.moments.sxx = sxx;
	c.moments.sxy = sxy;
	c.moments.syy = syy;
	return c;
}

bool same_bits(double a, double b)
{
	return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b);
}

std::string describe(const Component &c)
{
	std::ostringstream s;
	s << "area " << c.area << " box " << c.box << " n " << c.moments.n << " sx " << c.moments.sx
	  << " sy " << c.moments.sy << " sxx " << c.moments.sxx << " sxy " << c.moments.sxy
	  << " syy " << c.moments.syy;
	return s.str();
}

// Empty when equal bit for bit, else the first difference.
std::string component_difference(const std::vector<Component> &a, const std::vector<Component> &b)
{
	if (a.size() != b.size())
		return std::to_string(a.size()) + " components vs " + std::to_string(b.size());
	for (std::size_t i = 0; i < a.size(); ++i) {
		const PixelMoments &m = a[i].moments, &n = b[i].moments;
		if (a[i].area != b[i].area || a[i].box != b[i].box || !same_bits(m.n, n.n) ||
		    !same_bits(m.sx, n.sx) || !same_bits(m.sy, n.sy) || !same_bits(m.sxx, n.sxx) ||
		    !same_bits(m.sxy, n.sxy) || !same_bits(m.syy, n.syy))
			return "component " + std::to_string(i + 1) + ": " + describe(a[i]) +
			       " vs " + describe(b[i]);
	}
	return "";
}

std::string label_difference(const cv::Mat &a, const cv::Mat &b)
{
	if (a.size() != b.size() || a.type() != b.type())
		return "size or type differs";
	for (int y = 0; y < a.rows; ++y)
		for (int x = 0; x < a.cols; ++x)
			if (a.at<int>(y, x) != b.at<int>(y, x)) {
				std::ostringstream s;
				s << cv::countNonZero(a != b) << " labels differ, first at (" << x
				  << ", " << y << "): " << a.at<int>(y, x) << " vs "
				  << b.at<int>(y, x);
				return s.str();
			}
	return "";
}

struct Result {
	std::string who;
	cv::Mat labels;
	std::vector<Component> components;
};

// The reference and the labeller on every available ISA.
std::vector<Result> every_labelling(const cv::Mat &mask, int min_area)
{
	std::vector<Result> results(1);
	results[0].who = "reference";
	handtrack::label_components_reference(mask, min_area, results[0].labels,
					      results[0].components);
	ComponentLabeller labeller(mask.size());
	for (Isa isa : kIsas) {
		if (!handtrack::isa_available(isa))
			continue;
		Result r;
		r.who = "labeller " + std::string(to_string(isa));
		std::string error;
		EXPECT_TRUE(labeller.label(mask, min_area, r.labels, r.components, isa, &error))
			<< error;
		results.push_back(std::move(r));
	}
	return results;
}

void expect_labelling(const Picture &p, int min_area, const std::vector<Component> &expected)
{
	for (const Result &r : every_labelling(p.mask, min_area)) {
		EXPECT_EQ(label_difference(r.labels, p.labels), "") << r.who;
		EXPECT_EQ(component_difference(r.components, expected), "") << r.who;
	}
}

// Hand-worked cases. Moments are sums over the pixels (x, y) of 1, x, y, x^2,
// xy, y^2, each written out below.

TEST(ComponentLabellerHandWorked, LShape)
{
	// Pixels (1,1) (1,2) (1,3) (2,3) (3,3).
	// sx = 1+1+1+2+3 = 8, sy = 1+2+3+3+3 = 12, sxx = 1+1+1+4+9 = 16,
	// sxy = 1+2+3+6+9 = 21, syy = 1+4+9+9+9 = 32.
	const Picture p = picture({".....", //
				   ".1...", //
				   ".1...", //
				   ".111."});
	expect_labelling(p, 0, {component(5, {1, 1, 3, 3}, 8, 12, 16, 21, 32)});
}

TEST(ComponentLabellerHandWorked, DiagonalNeighboursAreOneComponent)
{
	// (0,0) and (1,1): sx = 1, sy = 1, sxx = 1, sxy = 1, syy = 1.
	expect_labelling(picture({"1.", ".1"}), 0, {component(2, {0, 0, 2, 2}, 1, 1, 1, 1, 1)});
	// (1,0) and (0,1): the first pixel is (1,0); sxy = 0.
	expect_labelling(picture({".1", "1."}), 0, {component(2, {0, 0, 2, 2}, 1, 1, 1, 0, 1)});
}

TEST(ComponentLabellerHandWorked, RunsTouchAtTheirEndsAcrossRows)
{
	// Row 0 run x 0..2, row 1 run x 3..5: (2,0) and (3,1) touch diagonally.
	// sx = 0+1+2+3+4+5 = 15, sy = 3, sxx = 0+1+4+9+16+25 = 55,
	// sxy = 3+4+5 = 12, syy = 3.
	expect_labelling(picture({"111...", "...111"}), 0,
			 {component(6, {0, 0, 6, 2}, 15, 3, 55, 12, 3)});
	// The mirror: row 0 run 3..5 above row 1 run 0..2. sxy = 0+1+2 = 3.
	expect_labelling(picture({"...111", "111..."}), 0,
			 {component(6, {0, 0, 6, 2}, 15, 3, 55, 3, 3)});
	// One column further apart they do not touch. Row 0: x 0..2, sx = 3,
	// sxx = 5. Row 1: x 4..5, sx = 9, sy = 2, sxx = 41, sxy = 9, syy = 2.
	expect_labelling(picture({"111...", "....22"}), 0,
			 {component(3, {0, 0, 3, 1}, 3, 0, 5, 0, 0),
			  component(2, {4, 1, 2, 1}, 9, 2, 41, 9, 2)});
}

TEST(ComponentLabellerHandWorked, UShapeArmsMergeLate)
{
	// The right arm starts as its own run at (4,0), after the dot at (2,0),
	// and joins the U only in row 2: the U is still label 1 everywhere and
	// the dot, whose first pixel comes second in raster order, is 2.
	// U: (0,0) (4,0) (0,1) (4,1) and row 2 x 0..4.
	// sx = 4 + 4 + (0+1+2+3+4) = 18, sy = 1+1 + 5*2 = 12,
	// sxx = 16 + 16 + 30 = 62, sxy = 1*4 + 2*10 = 24, syy = 1+1 + 5*4 = 22.
	// Dot (2,0): sx = 2, sxx = 4.
	const Picture p = picture({"1.2.1", //
				   "1...1", //
				   "11111"});
	expect_labelling(p, 0,
			 {component(9, {0, 0, 5, 3}, 18, 12, 62, 24, 22),
			  component(1, {2, 0, 1, 1}, 2, 0, 4, 0, 0)});
}

TEST(ComponentLabellerHandWorked, ManyArmsMergeIntoTheFirst)
{
	// A comb whose teeth start as separate runs and merge through the bar
	// in the last row: all one component, label 1.
	// Teeth at x 0, 2, 4, 6 in rows 0..2 and the bar x 0..6 in row 3.
	// sx = 3*(0+2+4+6) + 21 = 57, sy = 4*(0+1+2) + 7*3 = 33,
	// sxx = 3*(0+4+16+36) + 91 = 259, sxy = (0+1+2)*12 + 3*21 = 99,
	// syy = 4*(0+1+4) + 7*9 = 83.
	const Picture p = picture({"1.1.1.1", //
				   "1.1.1.1", //
				   "1.1.1.1", //
				   "1111111"});
	expect_labelling(p, 0, {component(19, {0, 0, 7, 4}, 57, 33, 259, 99, 83)});
}

TEST(ComponentLabellerHandWorked, MinAreaDropsSmallComponentsAndRenumbers)
{
	// A (3 pixels, first), B (1 pixel, dropped), C (2 pixels).
	// A: (0,0) (1,0) (0,1): sx = 1, sy = 1, sxx = 1, sxy = 0, syy = 1.
	// C: (3,2) (4,2): sx = 7, sy = 4, sxx = 25, sxy = 14, syy = 8.
	const Picture p = picture({"11..x", //
				   "1....", //
				   "...22"});
	const std::vector<Component> expected = {component(3, {0, 0, 2, 2}, 1, 1, 1, 0, 1),
						 component(2, {3, 2, 2, 1}, 7, 4, 25, 14, 8)};
	expect_labelling(p, 2, expected);
	// Everything under the minimum: all zero, no component.
	const Picture none = picture({"xx..x", //
				      "x....", //
				      "...xx"});
	expect_labelling(none, 4, {});
	// min_area 0 and 1 keep every component.
	const Picture all = picture({"11..2", //
				     "1....", //
				     "...33"});
	const std::vector<Component> three = {
		expected[0], component(1, {4, 0, 1, 1}, 4, 0, 16, 0, 0), expected[1]};
	expect_labelling(all, 0, three);
	expect_labelling(all, 1, three);
}

TEST(ComponentLabellerHandWorked, AllZeroAndAll255)
{
	const cv::Mat zero(9, 67, CV_8UC1, cv::Scalar(0));
	for (const Result &r : every_labelling(zero, 0)) {
		EXPECT_EQ(cv::countNonZero(r.labels), 0) << r.who;
		EXPECT_TRUE(r.components.empty()) << r.who;
	}
	// 67 x 9, every pixel: sum x per row = 66*67/2 = 2211, sum y per column
	// = 0+...+8 = 36, sum x^2 per row = 66*67*133/6 = 98021, sum y^2 per
	// column = 204. sx = 9*2211 = 19899, sy = 67*36 = 2412,
	// sxx = 9*98021 = 882189, sxy = 2211*36 = 79596, syy = 67*204 = 13668.
	const cv::Mat full(9, 67, CV_8UC1, cv::Scalar(255));
	const cv::Mat ones(9, 67, CV_32S, cv::Scalar(1));
	for (const Result &r : every_labelling(full, 0)) {
		EXPECT_EQ(label_difference(r.labels, ones), "") << r.who;
		EXPECT_EQ(
			component_difference(r.components, {component(603, {0, 0, 67, 9}, 19899,
								      2412, 882189, 79596, 13668)}),
			"")
			<< r.who;
	}
	for (const Result &r : every_labelling(full, 604)) {
		EXPECT_EQ(cv::countNonZero(r.labels), 0) << r.who;
		EXPECT_TRUE(r.components.empty()) << r.who;
	}
}

TEST(ComponentLabellerHandWorked, RunsAcrossVectorBoundaries)
{
	// One row of 37: a run over x 14..34 (across the 16- and 32-pixel block
	// edges) and a pixel at x 36, the last column.
	// Run: 21 pixels, sx = 21*(14+34)/2 = 504,
	// sxx = (34*35*69 - 13*14*27)/6 = 13685 - 819 = 12866. Pixel: sx 36, sxx 1296.
	std::string row(37, '.');
	std::fill(row.begin() + 14, row.begin() + 35, '1');
	row[36] = '2';
	expect_labelling(picture({row}), 0,
			 {component(21, {14, 0, 21, 1}, 504, 0, 12866, 0, 0),
			  component(1, {36, 0, 1, 1}, 36, 0, 1296, 0, 0)});
	// The same run with a second row that ends exactly at x 32 and starts at
	// x 15: x 15..31 in row 1, 17 pixels, sx = 17*23 = 391,
	// sxx = (31*32*63 - 14*15*29)/6 = 10416 - 1015 = 9401; so sy = 17,
	// sxy = 391, syy = 17 on top of row 0's sums.
	std::string below(37, '.');
	std::fill(below.begin() + 15, below.begin() + 32, '1');
	expect_labelling(picture({row, below}), 0,
			 {component(38, {14, 0, 21, 2}, 895, 17, 22267, 391, 17),
			  component(1, {36, 0, 1, 1}, 36, 0, 1296, 0, 0)});
}

TEST(ComponentLabellerHandWorked, OnePixelWideImages)
{
	// A column of 7 with pixels at y 0, 1 and 3, 4, 5.
	// First: sy = 1, syy = 1. Second: sy = 12, syy = 9+16+25 = 50.
	expect_labelling(picture({"1", "1", ".", "2", "2", "2", "."}), 0,
			 {component(2, {0, 0, 1, 2}, 0, 1, 0, 0, 1),
			  component(3, {0, 3, 1, 3}, 0, 12, 0, 0, 50)});
	expect_labelling(picture({"."}), 0, {});
	expect_labelling(picture({"1"}), 0, {component(1, {0, 0, 1, 1}, 0, 0, 0, 0, 0)});
	expect_labelling(picture({"x"}), 2, {});
	// A row of 1 x 5 with two runs: x 0..1 (sx 1, sxx 1) and x 4 (sx 4, sxx 16).
	expect_labelling(picture({"11..2"}), 0,
			 {component(2, {0, 0, 2, 1}, 1, 0, 1, 0, 0),
			  component(1, {4, 0, 1, 1}, 4, 0, 16, 0, 0)});
}

TEST(ComponentLabellerHandWorked, AnyNonzeroValueIsForeground)
{
	// 1, 127, 128 (the sign bit) and 255 are all foreground.
	cv::Mat mask = (cv::Mat_<std::uint8_t>(1, 6) << 1, 127, 0, 128, 255, 0);
	// x 0..1: sx 1, sxx 1; x 3..4: sx 7, sxx 25.
	for (const Result &r : every_labelling(mask, 0))
		EXPECT_EQ(component_difference(r.components,
					       {component(2, {0, 0, 2, 1}, 1, 0, 1, 0, 0),
						component(2, {3, 0, 2, 1}, 7, 0, 25, 0, 0)}),
			  "")
			<< r.who;
}

TEST(ComponentLabellerHandWorked, ScalarRunFinder)
{
	const std::string row = "..XX.X...XXX";
	std::vector<std::uint8_t> bytes;
	for (char c : row)
		bytes.push_back(c == 'X' ? 200 : 0);
	std::vector<int> starts(6), ends(6);
	const int n = handtrack::find_row_runs(bytes.data(), static_cast<int>(bytes.size()),
					       starts.data(), ends.data(), Isa::Scalar);
	ASSERT_EQ(n, 3);
	EXPECT_EQ(starts[0], 2);
	EXPECT_EQ(ends[0], 4);
	EXPECT_EQ(starts[1], 5);
	EXPECT_EQ(ends[1], 6);
	EXPECT_EQ(starts[2], 9);
	EXPECT_EQ(ends[2], 12);
}

// Errors and the contract's edges.

TEST(ComponentLabellerErrors, MaskLargerThanMaxSize)
{
	ComponentLabeller labeller(cv::Size(64, 48));
	cv::Mat labels;
	std::vector<Component> out;
	std::string error;
	EXPECT_FALSE(labeller.label(cv::Mat(48, 65, CV_8UC1, cv::Scalar(255)), 0, labels, out,
				    Isa::Scalar, &error));
	EXPECT_NE(error.find("65x48"), std::string::npos) << error;
	EXPECT_NE(error.find("64x48"), std::string::npos) << error;
	error.clear();
	EXPECT_FALSE(labeller.label(cv::Mat(49, 10, CV_8UC1, cv::Scalar(255)), 0, labels, out,
				    Isa::Scalar, &error));
	EXPECT_NE(error.find("10x49"), std::string::npos) << error;
	// No error string asked for: still false.
	EXPECT_FALSE(labeller.label(cv::Mat(49, 10, CV_8UC1), 0, labels, out));
	// At the maximum, and smaller, it works.
	EXPECT_TRUE(labeller.label(cv::Mat(48, 64, CV_8UC1, cv::Scalar(255)), 0, labels, out));
	EXPECT_EQ(out.size(), 1u);
	EXPECT_TRUE(labeller.label(cv::Mat(3, 5, CV_8UC1, cv::Scalar(255)), 0, labels, out));
	EXPECT_EQ(labels.size(), cv::Size(5, 3));
}

TEST(ComponentLabellerErrors, WrongMaskType)
{
	ComponentLabeller labeller(cv::Size(8, 8));
	cv::Mat labels;
	std::vector<Component> out;
	std::string error;
	EXPECT_FALSE(labeller.label(cv::Mat(4, 4, CV_8UC3, cv::Scalar::all(255)), 0, labels, out,
				    Isa::Scalar, &error));
	EXPECT_NE(error.find("CV_8UC1"), std::string::npos) << error;
}

TEST(ComponentLabellerErrors, UnavailableIsaThrows)
{
	for (Isa isa : kIsas) {
		if (handtrack::isa_available(isa))
			continue;
		ComponentLabeller labeller(cv::Size(8, 8));
		cv::Mat labels;
		std::vector<Component> out;
		EXPECT_THROW(
			labeller.label(cv::Mat(4, 4, CV_8UC1, cv::Scalar(0)), 0, labels, out, isa),
			std::invalid_argument)
			<< to_string(isa);
		return;
	}
	GTEST_SKIP() << "every ISA is available on this build and CPU";
}

TEST(ComponentLabellerErrors, SizesBeyondExactMoments)
{
	EXPECT_THROW(ComponentLabeller(cv::Size(-1, 5)), std::invalid_argument);
	// 20000^4 / 3 > 2^53: sum of x^2 over a full image would round.
	EXPECT_THROW(ComponentLabeller(cv::Size(20000, 20000)), std::invalid_argument);
}

TEST(ComponentLabellerErrors, EmptyMask)
{
	ComponentLabeller labeller(cv::Size(8, 8));
	cv::Mat labels(3, 3, CV_32S, cv::Scalar(7));
	std::vector<Component> out(2);
	EXPECT_TRUE(labeller.label(cv::Mat(), 0, labels, out));
	EXPECT_TRUE(labels.empty());
	EXPECT_TRUE(out.empty());
}

// Random masks.

// Foreground with probability density, each foreground pixel a random value
// in 1..255.
cv::Mat random_mask(cv::Size size, double density, std::uint64_t seed)
{
	cv::RNG rng(seed);
	cv::Mat draw(size, CV_32F), values(size, CV_8UC1);
	rng.fill(draw, cv::RNG::UNIFORM, 0.0, 1.0);
	rng.fill(values, cv::RNG::UNIFORM, 1, 256);
	cv::Mat mask = cv::Mat::zeros(size, CV_8UC1);
	values.copyTo(mask, draw < density);
	return mask;
}

// Blurred noise thresholded: blobs with holes and ragged edges, closer to skin
// masks than independent pixels.
cv::Mat blob_mask(cv::Size size, double sigma, std::uint64_t seed)
{
	cv::Mat noise(size, CV_8UC1);
	cv::RNG(seed).fill(noise, cv::RNG::UNIFORM, 0, 256);
	cv::GaussianBlur(noise, noise, cv::Size(), sigma);
	return noise > 130;
}

struct Case {
	std::string name;
	cv::Mat mask;
};

std::string size_name(cv::Size s)
{
	return std::to_string(s.width) + "x" + std::to_string(s.height);
}

std::vector<Case> random_cases()
{
	const cv::Size sizes[] = {{1, 1},   {1, 40},  {40, 1},   {2, 2},    {3, 7},   {15, 9},
				  {16, 16}, {17, 5},  {31, 31},  {32, 8},   {33, 33}, {47, 3},
				  {63, 20}, {64, 64}, {65, 17},  {100, 77}, {97, 61}, {320, 240},
				  {333, 9}, {641, 3}, {640, 480}};
	const double densities[] = {0.02, 0.3, 0.5, 0.7, 0.98};
	std::vector<Case> cases;
	std::uint64_t seed = 11;
	for (const cv::Size s : sizes) {
		for (double d : densities)
			cases.push_back({size_name(s) + " density " + std::to_string(d),
					 random_mask(s, d, seed++)});
		if (s.width >= 8 && s.height >= 8)
			for (double sigma : {1.0, 3.0})
				cases.push_back({size_name(s) + " blobs " + std::to_string(sigma),
						 blob_mask(s, sigma, seed++)});
	}
	return cases;
}

// Real skin masks: frames 0, 12 and 24 of every eval clip, resized to widths
// 320 (the tracker's processing width), 333 (not a multiple of any vector
// width) and 640, thresholded for skin hues in HSV. Empty without the data.
const std::vector<Case> &real_masks()
{
	static const std::vector<Case> masks = [] {
		std::vector<Case> out;
		handtrack::test::for_eval_frames({0, 12, 24}, [&](const std::string &clip, int i,
								  const cv::Mat &frame) {
			for (int width : {320, 333, 640}) {
				const int height =
					(frame.rows * width + frame.cols / 2) / frame.cols;
				cv::Mat resized;
				cv::resize(frame, resized, cv::Size(width, height), 0, 0,
					   cv::INTER_AREA);
				const cv::Mat mask = handtrack::test::skin_mask_by_hue(resized);
				out.push_back({clip + " frame " + std::to_string(i) + " at " +
						       size_name(mask.size()),
					       mask});
			}
		});
		return out;
	}();
	return masks;
}

// The reference against OpenCV.

// How OpenCV's numbering relates to the reference's, on one mask.
struct OpenCvAgreement {
	bool same_order = false;         // OpenCV's label i is the reference's label i
	int components = 0;              // all of them
	int same_labels = 0;             // components that have the same label in both
	bool block_order = false;        // OpenCV's order is raster order of first 2x2 blocks
	bool survivors_in_order = false; // those of 10 pixels or more keep their relative order
};

// Checks the reference (min_area 0) against connectedComponentsWithStats on
// mask; returns how their numberings relate.
OpenCvAgreement expect_matches_opencv(const cv::Mat &mask, const std::string &what)
{
	cv::Mat labels;
	std::vector<Component> components;
	handtrack::label_components_reference(mask, 0, labels, components);
	cv::Mat cv_labels, stats, centroids;
	const int n =
		cv::connectedComponentsWithStats(mask, cv_labels, stats, centroids, 8, CV_32S);
	OpenCvAgreement agreement;
	agreement.components = n - 1;
	EXPECT_EQ(static_cast<int>(components.size()), n - 1) << what;
	if (static_cast<int>(components.size()) != n - 1)
		return agreement;

	// The same partition: a bijection between the two label sets, and
	// OpenCV's moments summed pixel by pixel in raster order.
	std::vector<int> to_cv(n, -1), to_ref(n, -1);
	std::vector<PixelMoments> cv_moments(n);
	// Each reference component's first 2x2 block (block row, block column):
	// two pixels of one block are 8-neighbours, so no block has two components.
	std::vector<std::pair<int, int>> first_block(n, {INT_MAX, INT_MAX});
	bool bijective = true;
	for (int y = 0; y < mask.rows; ++y) {
		for (int x = 0; x < mask.cols; ++x) {
			const int r = labels.at<int>(y, x), c = cv_labels.at<int>(y, x);
			if ((r == 0) != (c == 0) || (r != 0 && (to_cv[r] != -1 && to_cv[r] != c)) ||
			    (c != 0 && to_ref[c] != -1 && to_ref[c] != r)) {
				bijective = false;
				continue;
			}
			if (r == 0)
				continue;
			to_cv[r] = c;
			to_ref[c] = r;
			cv_moments[c].add(x, y);
			first_block[r] = std::min(first_block[r], std::make_pair(y / 2, x / 2));
		}
	}
	EXPECT_TRUE(bijective) << what;
	if (!bijective)
		return agreement;
	std::vector<int> by_block, survivors;
	for (int r = 1; r < n; ++r) {
		by_block.push_back(r);
		if (components[r - 1].area >= 10)
			survivors.push_back(to_cv[r]);
	}
	std::stable_sort(by_block.begin(), by_block.end(),
			 [&](int a, int b) { return first_block[a] < first_block[b]; });
	agreement.block_order = true;
	for (int i = 0; i < n - 1; ++i)
		agreement.block_order = agreement.block_order && to_cv[by_block[i]] == i + 1;
	agreement.survivors_in_order = std::is_sorted(survivors.begin(), survivors.end());
	agreement.same_order = true;
	for (int r = 1; r < n; ++r) {
		const int c = to_cv[r];
		agreement.same_order = agreement.same_order && c == r;
		agreement.same_labels += c == r;
		Component expected;
		expected.area = stats.at<int>(c, cv::CC_STAT_AREA);
		expected.box = cv::Rect(
			stats.at<int>(c, cv::CC_STAT_LEFT), stats.at<int>(c, cv::CC_STAT_TOP),
			stats.at<int>(c, cv::CC_STAT_WIDTH), stats.at<int>(c, cv::CC_STAT_HEIGHT));
		expected.moments = cv_moments[c];
		EXPECT_EQ(component_difference({components[r - 1]}, {expected}), "")
			<< what << ", reference component " << r;
	}
	return agreement;
}

TEST(ComponentLabellerReference, MatchesOpenCvOnRandomMasks)
{
	for (const Case &c : random_cases())
		expect_matches_opencv(c.mask, c.name);
}

TEST(ComponentLabellerReference, MinAreaKeepsExactlyTheLargeOpenCvComponents)
{
	for (const Case &c : random_cases()) {
		cv::Mat cv_labels, stats, centroids;
		cv::connectedComponentsWithStats(c.mask, cv_labels, stats, centroids, 8, CV_32S);
		for (int min_area : {2, 5, 40}) {
			cv::Mat labels;
			std::vector<Component> out;
			handtrack::label_components_reference(c.mask, min_area, labels, out);
			int wrong = 0;
			for (int y = 0; y < c.mask.rows; ++y)
				for (int x = 0; x < c.mask.cols; ++x) {
					const int l = cv_labels.at<int>(y, x);
					const bool kept =
						l != 0 &&
						stats.at<int>(l, cv::CC_STAT_AREA) >= min_area;
					wrong += kept != (labels.at<int>(y, x) != 0);
				}
			EXPECT_EQ(wrong, 0) << c.name << ", min_area " << min_area;
			for (const Component &k : out)
				EXPECT_GE(k.area, min_area) << c.name;
		}
	}
}

TEST(ComponentLabellerReference, MatchesOpenCvOnRealMasks)
{
	const std::vector<Case> &masks = real_masks();
	if (masks.empty())
		GTEST_SKIP() << "no eval clips under "
			     << handtrack::test::data_dir() / "eval/clips";
	// Whether OpenCV numbers components in raster order of their first pixel
	// (as the labeller does) is measured and reported, not asserted: it is
	// OpenCV's behaviour, not ours. With OpenCV's default threads and with one.
	const int threads = cv::getNumThreads();
	for (int t : {threads, 1}) {
		cv::setNumThreads(t);
		int same = 0, components = 0, same_labels = 0, block_order = 0, survivors = 0;
		for (const Case &c : masks) {
			const OpenCvAgreement a = expect_matches_opencv(c.mask, c.name);
			same += a.same_order;
			components += a.components;
			same_labels += a.same_labels;
			block_order += a.block_order;
			survivors += a.survivors_in_order;
		}
		std::cout << "[          ] OpenCV with " << t << " thread(s), " << masks.size()
			  << " real masks: numbered in raster order of first pixels on " << same
			  << " (" << same_labels << " of " << components
			  << " components keep their label); in raster order of first 2x2 blocks"
			  << " on " << block_order << "; components of 10+ pixels in the same"
			  << " relative order on " << survivors << "\n";
	}
	cv::setNumThreads(threads);
}

// OpenCV's numbering, filtered and renumbered as src/clusters.cpp did with it: what
// ComponentOrder::FirstBlock must reproduce, label for label.
cv::Mat opencv_survivor_labels(const cv::Mat &mask, int min_area)
{
	cv::Mat labels, stats, centroids;
	const int n = cv::connectedComponentsWithStats(mask, labels, stats, centroids, 8, CV_32S);
	std::vector<int> remap(size_t(n), 0);
	int next = 0;
	for (int i = 1; i < n; ++i)
		if (stats.at<int>(i, cv::CC_STAT_AREA) >= min_area)
			remap[size_t(i)] = ++next;
	for (int y = 0; y < labels.rows; ++y)
		for (int x = 0; x < labels.cols; ++x)
			labels.at<int>(y, x) = remap[size_t(labels.at<int>(y, x))];
	return labels;
}

// B's first pixel (row 0, column 5) comes before A's (row 1, column 0), but A's first
// 2x2 block, (0, 0), comes before B's, (0, 2).
TEST(ComponentLabellerHandWorked, BlockOrderPutsTheFirstBlockFirst)
{
	cv::Mat mask = cv::Mat::zeros(4, 8, CV_8U);
	mask.at<uchar>(0, 5) = 255; // B
	mask.at<uchar>(1, 0) = 255; // A
	mask.at<uchar>(2, 0) = 255;
	ComponentLabeller l(mask.size());
	cv::Mat labels;
	std::vector<Component> out;
	ASSERT_TRUE(l.label(mask, 0, labels, out, Isa::Scalar));
	EXPECT_EQ(labels.at<int>(0, 5), 1);
	EXPECT_EQ(labels.at<int>(1, 0), 2);
	ASSERT_TRUE(
		l.label(mask, 0, labels, out, Isa::Scalar, nullptr, ComponentOrder::FirstBlock));
	EXPECT_EQ(labels.at<int>(1, 0), 1);
	EXPECT_EQ(labels.at<int>(2, 0), 1);
	EXPECT_EQ(labels.at<int>(0, 5), 2);
	ASSERT_EQ(out.size(), 2u);
	EXPECT_EQ(out[0].area, 2);
	EXPECT_EQ(out[1].area, 1);
	EXPECT_EQ(out[0].box, cv::Rect(0, 1, 1, 2));
	// And OpenCV agrees.
	const cv::Mat cv_labels = opencv_survivor_labels(mask, 0);
	EXPECT_EQ(cv::norm(labels, cv_labels, cv::NORM_INF), 0.0);
}

// The block order is OpenCV's own on real skin masks, after the size filter too.
TEST(ComponentLabellerReference, BlockOrderIsOpenCvsOnRealMasks)
{
	const std::vector<Case> &masks = real_masks();
	if (masks.empty())
		GTEST_SKIP() << "no eval clips under "
			     << handtrack::test::data_dir() / "eval/clips";
	for (const Case &c : masks) {
		for (int min_area : {0, 10}) {
			ComponentLabeller l(c.mask.size());
			cv::Mat labels;
			std::vector<Component> out;
			ASSERT_TRUE(l.label(c.mask, min_area, labels, out, best_isa(), nullptr,
					    ComponentOrder::FirstBlock));
			const cv::Mat expected = opencv_survivor_labels(c.mask, min_area);
			EXPECT_EQ(cv::norm(labels, expected, cv::NORM_INF), 0.0)
				<< c.name << " min_area " << min_area;
		}
	}
}

// Every ISA against the reference.

class ComponentLabellerIsa : public ::testing::TestWithParam<Isa>
{
protected:
	void SetUp() override
	{
		isa_ = GetParam();
		if (!handtrack::isa_available(isa_))
			GTEST_SKIP() << to_string(isa_) << " is not available on this build or CPU";
	}

	void expect_matches_reference(ComponentLabeller &labeller, const cv::Mat &mask,
				      int min_area, const std::string &what)
	{
		cv::Mat ref_labels;
		std::vector<Component> ref;
		handtrack::label_components_reference(mask, min_area, ref_labels, ref);
		std::string error;
		ASSERT_TRUE(labeller.label(mask, min_area, labels_, out_, isa_, &error))
			<< what << ": " << error;
		EXPECT_EQ(label_difference(labels_, ref_labels), "") << what;
		EXPECT_EQ(component_difference(out_, ref), "") << what;
	}

	Isa isa_ = Isa::Scalar;
	// Reused across masks of every size, so stale contents would show.
	cv::Mat labels_;
	std::vector<Component> out_;
};

TEST_P(ComponentLabellerIsa, RowRunsMatchTheScalarFinder)
{
	std::vector<std::vector<std::uint8_t>> rows;
	// Runs starting and ending on either side of each block edge.
	for (int width : {1, 2, 15, 16, 17, 31, 32, 33, 48, 63, 64, 65, 96, 100}) {
		for (int a = 0; a < width; a += 3)
			for (int b = a + 1; b <= width; b += 5) {
				std::vector<std::uint8_t> row(width, 0);
				std::fill(row.begin() + a, row.begin() + b, 255);
				rows.push_back(row);
			}
		rows.emplace_back(width, 0);
		rows.emplace_back(width, 1);
		std::vector<std::uint8_t> alternating(width);
		for (int x = 0; x < width; ++x)
			alternating[x] = x % 2 ? 0 : 128;
		rows.push_back(alternating);
		for (auto &v : alternating)
			v = v ? 0 : 255;
		rows.push_back(alternating);
	}
	cv::RNG rng(3);
	for (int i = 0; i < 2000; ++i) {
		const int width = rng.uniform(1, 300);
		const double density = rng.uniform(0.0, 1.0);
		std::vector<std::uint8_t> row(width);
		for (auto &v : row)
			v = rng.uniform(0.0, 1.0) < density ? rng.uniform(1, 256) : 0;
		rows.push_back(row);
	}
	constexpr int kCanary = -12345;
	for (const auto &row : rows) {
		const int cols = static_cast<int>(row.size());
		const std::size_t room = static_cast<std::size_t>(cols + 1) / 2;
		std::vector<int> s0(room), e0(room), s1(room + 1, kCanary), e1(room + 1, kCanary);
		const int n0 = handtrack::find_row_runs(row.data(), cols, s0.data(), e0.data(),
							Isa::Scalar);
		const int n1 =
			handtrack::find_row_runs(row.data(), cols, s1.data(), e1.data(), isa_);
		std::string text;
		for (std::uint8_t v : row)
			text += v ? 'X' : '.';
		ASSERT_EQ(n1, n0) << text;
		for (int i = 0; i < n0; ++i) {
			ASSERT_EQ(s1[i], s0[i]) << text << " run " << i;
			ASSERT_EQ(e1[i], e0[i]) << text << " run " << i;
		}
		// Nothing written past the worst case's room.
		EXPECT_EQ(s1[room], kCanary) << text;
		EXPECT_EQ(e1[room], kCanary) << text;
	}
}

TEST_P(ComponentLabellerIsa, RandomMasksMatchTheReference)
{
	ComponentLabeller labeller(cv::Size(641, 480));
	for (const Case &c : random_cases())
		for (int min_area : {0, 3, 25})
			expect_matches_reference(labeller, c.mask, min_area,
						 c.name + ", min_area " + std::to_string(min_area));
}

TEST_P(ComponentLabellerIsa, RealMasksMatchTheReference)
{
	const std::vector<Case> &masks = real_masks();
	if (masks.empty())
		GTEST_SKIP() << "no eval clips under "
			     << handtrack::test::data_dir() / "eval/clips";
	cv::Size largest(0, 0);
	for (const Case &c : masks)
		largest = cv::Size(std::max(largest.width, c.mask.cols),
				   std::max(largest.height, c.mask.rows));
	ComponentLabeller labeller(largest);
	for (const Case &c : masks)
		for (int min_area : {0, 10})
			expect_matches_reference(labeller, c.mask, min_area,
						 c.name + ", min_area " + std::to_string(min_area));
}

TEST_P(ComponentLabellerIsa, NonContinuousRoi)
{
	const cv::Mat big = random_mask(cv::Size(130, 90), 0.5, 21);
	ComponentLabeller labeller(big.size());
	for (const cv::Rect r : {cv::Rect(3, 5, 37, 21), cv::Rect(0, 0, 129, 90),
				 cv::Rect(50, 40, 80, 50), cv::Rect(1, 1, 1, 60)}) {
		const cv::Mat roi = big(r);
		ASSERT_FALSE(roi.isContinuous());
		expect_matches_reference(labeller, roi, 0, "roi " + size_name(r.size()));
	}
}

TEST_P(ComponentLabellerIsa, DoesNotReallocateAcrossCalls)
{
	const cv::Size size(320, 240);
	ComponentLabeller labeller(size);
	// Few components first, then the most a mask of this size can have (one
	// pixel in every 2x2 cell): out must already have room for them.
	cv::Mat sparse = cv::Mat::zeros(size, CV_8UC1);
	sparse.at<std::uint8_t>(100, 100) = 255;
	cv::Mat dots = cv::Mat::zeros(size, CV_8UC1);
	for (int y = 0; y < size.height; y += 2)
		for (int x = 0; x < size.width; x += 2)
			dots.at<std::uint8_t>(y, x) = 255;
	cv::Mat labels;
	std::vector<Component> out;
	ASSERT_TRUE(labeller.label(sparse, 0, labels, out, isa_));
	ASSERT_EQ(out.size(), 1u);
	const int *label_data = labels.ptr<int>();
	const Component *out_data = out.data();
	for (const cv::Mat &mask : {dots, random_mask(size, 0.5, 4), sparse, dots}) {
		ASSERT_TRUE(labeller.label(mask, 0, labels, out, isa_));
		EXPECT_EQ(labels.ptr<int>(), label_data);
		EXPECT_EQ(out.data(), out_data);
	}
	EXPECT_EQ(out.size(), static_cast<std::size_t>(160 * 120));
	// A caller's vector that is already larger is not reallocated either.
	std::vector<Component> roomy;
	roomy.reserve(100000);
	const Component *roomy_data = roomy.data();
	ASSERT_TRUE(labeller.label(dots, 0, labels, roomy, isa_));
	EXPECT_EQ(roomy.data(), roomy_data);
}

std::string isa_name(const ::testing::TestParamInfo<Isa> &info)
{
	return std::string(to_string(info.param));
}

INSTANTIATE_TEST_SUITE_P(ComponentLabeller, ComponentLabellerIsa, ::testing::ValuesIn(kIsas),
			 isa_name);

} // namespace
