// Connected components and their filters (ALGORITHM.md section 1, step 5)
// with the thesis preset: noise components below 10 pixels, and components
// below a quarter of the face area ("the smallest hand form is a fist"),
// are dropped; 8-connectivity; no morphology.
#include "handtrack/clusters.hpp"
#include "handtrack/config.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <set>

using handtrack::Cluster;
using handtrack::ClusterFinder;
using handtrack::Config;

namespace
{

ClusterFinder thesis_finder(double ellipse_scale = 1.0)
{
	return ClusterFinder(Config::thesis().clusters, ellipse_scale);
}

void fill(cv::Mat &mask, const cv::Rect &r)
{
	mask(r).setTo(255);
}

const Cluster *find_by_box(const std::vector<Cluster> &cs, const cv::Rect &box)
{
	for (const Cluster &c : cs)
		if (c.box == box)
			return &c;
	return nullptr;
}

// Every pixel of r in labels equals v.
bool all_labelled(const cv::Mat &labels, const cv::Rect &r, int v)
{
	return cv::countNonZero(labels(r) != v) == 0;
}

} // namespace

TEST(ClusterFinderTest, ThesisPresetValues)
{
	const auto c = Config::thesis().clusters;
	EXPECT_EQ(c.noise_min_area, 10);
	EXPECT_DOUBLE_EQ(c.min_area_face_fraction, 0.25);
	EXPECT_EQ(c.open_radius, 0);
	EXPECT_EQ(c.close_radius, 0);
}

// min_area = max(noise 10, int(0.25 x face area)), or 0.002 x frame area
// without a face.
TEST(ClusterFinderTest, MinAreaFromFace)
{
	ClusterFinder f = thesis_finder();
	const cv::Size frame(640, 480);
	cv::Rect face(0, 0, 40, 40); // 1600 / 4 = 400
	EXPECT_EQ(f.min_area(frame, &face), 400);
	face = cv::Rect(5, 5, 30, 30); // 900 / 4 = 225
	EXPECT_EQ(f.min_area(frame, &face), 225);
	face = cv::Rect(0, 0, 4, 4); // 16 / 4 = 4, below the noise floor 10
	EXPECT_EQ(f.min_area(frame, &face), 10);
	// 0.002 x 307200 = 614.4: a 614-pixel component is smaller, so the limit is 615.
	EXPECT_EQ(f.min_area(frame, nullptr), 615);
}

// With a 40 x 40 face (A = 1600, A/4 = 400): 400 and 420 pixels stay, 399 goes.
TEST(ClusterFinderTest, FistSizeFilter)
{
	cv::Mat mask = cv::Mat::zeros(100, 200, CV_8U);
	const cv::Rect keep_exact(10, 10, 20, 20);   // 400
	const cv::Rect drop(50, 10, 19, 21);         // 399
	const cv::Rect keep_larger(100, 10, 21, 20); // 420
	fill(mask, keep_exact);
	fill(mask, drop);
	fill(mask, keep_larger);
	ClusterFinder f = thesis_finder();
	const cv::Rect face(0, 0, 40, 40);
	cv::Mat labels;
	std::vector<Cluster> out;
	f.find(mask, f.min_area(mask.size(), &face), labels, out);
	ASSERT_EQ(out.size(), 2u);
	const Cluster *a = find_by_box(out, keep_exact), *b = find_by_box(out, keep_larger);
	ASSERT_NE(a, nullptr);
	ASSERT_NE(b, nullptr);
	EXPECT_EQ(a->area, 400);
	EXPECT_EQ(b->area, 420);
	EXPECT_EQ(find_by_box(out, drop), nullptr);
	// The dropped component is erased from the label image.
	ASSERT_EQ(labels.type(), CV_32S);
	EXPECT_TRUE(all_labelled(labels, drop, 0));
	EXPECT_TRUE(all_labelled(labels, keep_exact, a->label));
	EXPECT_TRUE(all_labelled(labels, keep_larger, b->label));
}

// BUG (src/clusters.cpp, ClusterFinder::min_area): the quarter face area is
// truncated to an int, and find() drops only components with area < that int,
// so with an odd-sided face a component one pixel smaller than a quarter of
// the face survives. A 61 x 61 face (the thesis preset's face at 320 x 240
// in the synthetic scene) has A/4 = 3721/4 = 930.25: a 930-pixel component
// (31 x 30) is smaller than that and must be dropped ("drop every component
// smaller than a quarter of the face area", ALGORITHM.md section 1 step 5);
// 931 pixels (7 x 133) must stay. The fix is to round the threshold up.
TEST(ClusterFinderTest, QuarterFaceAreaRoundsUp)
{
	cv::Mat mask = cv::Mat::zeros(200, 200, CV_8U);
	const cv::Rect smaller(10, 10, 31, 30); // 930 < 930.25
	const cv::Rect larger(100, 10, 7, 133); // 931 >= 930.25
	fill(mask, smaller);
	fill(mask, larger);
	ClusterFinder f = thesis_finder();
	const cv::Rect face(0, 0, 61, 61);
	cv::Mat labels;
	std::vector<Cluster> out;
	f.find(mask, f.min_area(mask.size(), &face), labels, out);
	EXPECT_TRUE(find_by_box(out, smaller) == nullptr)
		<< "a component of 930 pixels survived a size filter of 3721 / 4 = 930.25";
	EXPECT_TRUE(find_by_box(out, larger) != nullptr);
	EXPECT_EQ(out.size(), 1u);
}

// min_area 0 leaves only the noise filter: 9 pixels go, 10 stay.
TEST(ClusterFinderTest, NoiseFilter)
{
	cv::Mat mask = cv::Mat::zeros(40, 60, CV_8U);
	fill(mask, cv::Rect(2, 2, 3, 3));   // 9
	fill(mask, cv::Rect(20, 2, 2, 5));  // 10
	fill(mask, cv::Rect(40, 20, 1, 1)); // 1
	ClusterFinder f = thesis_finder();
	cv::Mat labels;
	std::vector<Cluster> out;
	f.find(mask, 0, labels, out);
	ASSERT_EQ(out.size(), 1u);
	EXPECT_EQ(out[0].area, 10);
	EXPECT_EQ(out[0].box, cv::Rect(20, 2, 2, 5));
	EXPECT_EQ(out[0].label, 1);
	EXPECT_EQ(cv::countNonZero(labels), 10);
}

// Two 4 x 4 squares that touch only at a corner, (13, 13)-(14, 14), are one
// component under 8-connectivity (32 pixels); under 4-connectivity they would
// be two of 16.
TEST(ClusterFinderTest, EightConnectivity)
{
	cv::Mat mask = cv::Mat::zeros(40, 40, CV_8U);
	fill(mask, cv::Rect(10, 10, 4, 4));
	fill(mask, cv::Rect(14, 14, 4, 4));
	ClusterFinder f = thesis_finder();
	cv::Mat labels;
	std::vector<Cluster> out;
	f.find(mask, 10, labels, out);
	ASSERT_EQ(out.size(), 1u);
	EXPECT_EQ(out[0].area, 32);
	EXPECT_EQ(out[0].box, cv::Rect(10, 10, 8, 8));
	// One empty column between them keeps them apart.
	mask.setTo(0);
	fill(mask, cv::Rect(10, 10, 4, 4));
	fill(mask, cv::Rect(15, 10, 4, 4));
	f.find(mask, 10, labels, out);
	EXPECT_EQ(out.size(), 2u);
}

// A 7 x 5 rectangle at (30, 50): n = 35, mean (33, 52), sums 35 x 33 = 1155 and
// 35 x 52 = 1820, variances (49-1)/12 = 4 and (25-1)/12 = 2, so the ellipse is
// (33, 52, 2, sqrt 2, 0) at scale 1 and (33, 52, 4, 2 sqrt 2, 0) at scale 2.
TEST(ClusterFinderTest, MomentsAndEllipseOfRectangle)
{
	cv::Mat mask = cv::Mat::zeros(80, 80, CV_8U);
	fill(mask, cv::Rect(30, 50, 7, 5));
	for (double scale : {1.0, 2.0}) {
		ClusterFinder f = thesis_finder(scale);
		cv::Mat labels;
		std::vector<Cluster> out;
		f.find(mask, 10, labels, out);
		ASSERT_EQ(out.size(), 1u);
		const Cluster &c = out[0];
		EXPECT_EQ(c.area, 35);
		EXPECT_EQ(c.box, cv::Rect(30, 50, 7, 5));
		EXPECT_DOUBLE_EQ(c.moments.n, 35.0);
		EXPECT_DOUBLE_EQ(c.moments.sx, 1155.0);
		EXPECT_DOUBLE_EQ(c.moments.sy, 1820.0);
		// sum x^2 = 5 x (30^2 + ... + 36^2) = 5 x 7651 = 38255
		EXPECT_DOUBLE_EQ(c.moments.sxx, 38255.0);
		EXPECT_NEAR(c.ellipse.cx, 33.0, 1e-12);
		EXPECT_NEAR(c.ellipse.cy, 52.0, 1e-12);
		EXPECT_NEAR(c.ellipse.alpha, scale * 2.0, 1e-9);
		EXPECT_NEAR(c.ellipse.beta, scale * std::sqrt(2.0), 1e-9);
		EXPECT_NEAR(c.ellipse.theta, 0.0, 1e-9);
	}
}

// Five components, the second and fourth too small: survivors are
// renumbered 1..3 with no gaps, the cluster list's labels match the image,
// and the image holds no other value.
TEST(ClusterFinderTest, LabelsRenumberedWithoutGaps)
{
	cv::Mat mask = cv::Mat::zeros(60, 200, CV_8U);
	const cv::Rect rects[5] = {
		{5, 5, 10, 10}, {25, 5, 3, 3}, {40, 5, 10, 10}, {60, 5, 2, 2}, {80, 30, 10, 10}};
	for (const cv::Rect &r : rects)
		fill(mask, r);
	ClusterFinder f = thesis_finder();
	cv::Mat labels;
	std::vector<Cluster> out;
	f.find(mask, 50, labels, out);
	ASSERT_EQ(out.size(), 3u);
	for (size_t i = 0; i < out.size(); ++i) {
		EXPECT_EQ(out[i].label, int(i) + 1);
		EXPECT_EQ(out[i].area, 100);
		EXPECT_TRUE(all_labelled(labels, out[i].box, out[i].label));
	}
	EXPECT_TRUE(all_labelled(labels, rects[1], 0));
	EXPECT_TRUE(all_labelled(labels, rects[3], 0));
	std::set<int> values;
	for (int y = 0; y < labels.rows; ++y)
		for (int x = 0; x < labels.cols; ++x)
			values.insert(labels.at<int>(y, x));
	EXPECT_EQ(values, (std::set<int>{0, 1, 2, 3}));
	EXPECT_EQ(cv::countNonZero(labels), 300);
}

// A second find() on the same finder starts from scratch.
TEST(ClusterFinderTest, ReusedFinderForgetsPreviousFrame)
{
	ClusterFinder f = thesis_finder();
	cv::Mat mask = cv::Mat::zeros(40, 40, CV_8U), labels;
	std::vector<Cluster> out;
	fill(mask, cv::Rect(0, 0, 10, 10));
	fill(mask, cv::Rect(20, 20, 10, 10));
	f.find(mask, 10, labels, out);
	ASSERT_EQ(out.size(), 2u);
	mask.setTo(0);
	f.find(mask, 10, labels, out);
	EXPECT_TRUE(out.empty());
	EXPECT_EQ(cv::countNonZero(labels), 0);
}
