// The hull of row extremes against cv::convexHull, which it replaces: the same points in
// the same order, on sets worked out by hand, on random row-ordered sets (dense and sparse,
// lines, single rows and columns) and on the components of real skin masks.
#include "handtrack/convex_hull.hpp"

#include "test_data.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <random>
#include <vector>

using namespace handtrack;

namespace
{

std::vector<cv::Point> ours(const std::vector<cv::Point> &points)
{
	std::vector<cv::Point> hull;
	std::vector<int> work;
	hull.reserve(points.size());
	work.reserve(2 * points.size());
	const cv::Point *hull_buffer = hull.data();
	const int *work_buffer = work.data();
	EXPECT_TRUE(convex_hull_of_rows(points, hull, work));
	// Within the capacities the header asks for, neither vector is reallocated.
	EXPECT_EQ(hull.data(), hull_buffer);
	EXPECT_EQ(work.data(), work_buffer);
	return hull;
}

std::vector<cv::Point> opencvs(const std::vector<cv::Point> &points)
{
	std::vector<cv::Point> hull;
	if (!points.empty())
		cv::convexHull(points, hull);
	return hull;
}

// The first and last pixel of each row of label in labels, as the tracker takes them.
std::vector<cv::Point> row_extremes(const cv::Mat &labels, int label, const cv::Rect &box)
{
	std::vector<cv::Point> points;
	for (int y = box.y; y < box.y + box.height; ++y) {
		int first = -1, last = -1;
		for (int x = box.x; x < box.x + box.width; ++x)
			if (labels.at<int>(y, x) == label) {
				if (first < 0)
					first = x;
				last = x;
			}
		if (first >= 0) {
			points.emplace_back(first, y);
			if (last != first)
				points.emplace_back(last, y);
		}
	}
	return points;
}

} // namespace

TEST(ConvexHull, SetsWorkedOutByHand)
{
	// A square: from OpenCV's last point in x-then-y order, (9, 4), towards greater y.
	EXPECT_EQ(ours({{5, 3}, {9, 3}, {5, 4}, {9, 4}}),
		  (std::vector<cv::Point>{{9, 4}, {5, 4}, {5, 3}, {9, 3}}));
	// (6, 4) and (7, 5) lie on the edge from (5, 3) to (8, 6) and are dropped; the three
	// corners are inputs 0, 3 and 4, so the cycle turns to begin at input 0.
	EXPECT_EQ(ours({{5, 3}, {6, 4}, {7, 5}, {9, 5}, {8, 6}}),
		  (std::vector<cv::Point>{{5, 3}, {9, 5}, {8, 6}}));
	// On one line: the two ends, the greater in x-then-y order first.
	EXPECT_EQ(ours({{5, 3}, {9, 3}}), (std::vector<cv::Point>{{9, 3}, {5, 3}}));
	EXPECT_EQ(ours({{5, 3}, {5, 4}, {5, 5}}), (std::vector<cv::Point>{{5, 5}, {5, 3}}));
	EXPECT_EQ(ours({{8, 3}, {7, 4}, {6, 5}}), (std::vector<cv::Point>{{8, 3}, {6, 5}}));
	EXPECT_EQ(ours({{5, 3}}), (std::vector<cv::Point>{{5, 3}}));
	EXPECT_EQ(ours({}), (std::vector<cv::Point>{}));
}

TEST(ConvexHull, RefusesPointsOutOfRowOrder)
{
	std::vector<cv::Point> hull = {{1, 1}};
	std::vector<int> work;
	EXPECT_FALSE(convex_hull_of_rows(std::vector<cv::Point>{{9, 3}, {5, 3}}, hull, work));
	EXPECT_FALSE(convex_hull_of_rows(std::vector<cv::Point>{{5, 4}, {5, 3}}, hull, work));
	EXPECT_FALSE(convex_hull_of_rows(std::vector<cv::Point>{{5, 3}, {5, 3}}, hull, work));
	EXPECT_EQ(hull, (std::vector<cv::Point>{{1, 1}}));
}

TEST(ConvexHull, RandomRowSetsAreOpenCvs)
{
	std::mt19937 rng(17);
	int compared = 0;
	for (int trial = 0; trial < 20000; ++trial) {
		std::uniform_int_distribution<int> rows_d(1, trial % 4 == 0 ? 4 : 200);
		const int rows = rows_d(rng);
		const int width =
			std::uniform_int_distribution<int>(1, trial % 3 == 0 ? 3 : 400)(rng);
		const int gap = std::uniform_int_distribution<int>(0, 4)(
			rng); // rows left empty, 1 in gap+1
		std::vector<cv::Point> points;
		const int y0 = std::uniform_int_distribution<int>(-50, 500)(rng);
		const int x0 = std::uniform_int_distribution<int>(-50, 500)(rng);
		for (int y = y0; y < y0 + rows; ++y) {
			if (gap > 0 && std::uniform_int_distribution<int>(0, gap)(rng) != 0)
				continue;
			int a = std::uniform_int_distribution<int>(0, width - 1)(rng);
			int b = std::uniform_int_distribution<int>(0, width - 1)(rng);
			if (a > b)
				std::swap(a, b);
			points.emplace_back(x0 + a, y);
			if (b != a && trial % 5 != 0) // some sets: one point a row
				points.emplace_back(x0 + b, y);
		}
		ASSERT_EQ(ours(points), opencvs(points)) << "trial " << trial;
		++compared;
	}
	EXPECT_EQ(compared, 20000);
}

TEST(ConvexHull, LinesAreOpenCvs)
{
	// Exactly collinear sets, where the hull degenerates: slopes 0, 1, -1, 1/2, 2, vertical.
	const cv::Point steps[] = {{1, 0}, {1, 1}, {-1, 1}, {2, 1}, {1, 2}, {0, 1}, {-3, 1}};
	for (const cv::Point &d : steps)
		for (int n = 1; n <= 9; ++n) {
			std::vector<cv::Point> points;
			for (int i = 0; i < n; ++i)
				points.emplace_back(40 + i * d.x, 7 + i * d.y);
			if (d.y == 0) // one row: in x order
				std::sort(points.begin(), points.end(),
					  [](auto a, auto b) { return a.x < b.x; });
			ASSERT_EQ(ours(points), opencvs(points)) << d << " n " << n;
		}
}

TEST(ConvexHull, RealSkinComponentsAreOpenCvs)
{
	int components = 0, large = 0;
	test::for_eval_frames({0, 20, 40, 60}, [&](const std::string &clip, int frame,
						   const cv::Mat &bgr) {
		for (const cv::Size size : {cv::Size(320, 240), cv::Size(640, 480)}) {
			cv::Mat small, labels, stats, centroids;
			cv::resize(bgr, small, size, 0, 0, cv::INTER_AREA);
			const cv::Mat mask = test::skin_mask_by_hue(small);
			const int n = cv::connectedComponentsWithStats(mask, labels, stats,
								       centroids, 8, CV_32S);
			for (int l = 1; l < n; ++l) {
				const cv::Rect box(stats.at<int>(l, cv::CC_STAT_LEFT),
						   stats.at<int>(l, cv::CC_STAT_TOP),
						   stats.at<int>(l, cv::CC_STAT_WIDTH),
						   stats.at<int>(l, cv::CC_STAT_HEIGHT));
				const std::vector<cv::Point> points = row_extremes(labels, l, box);
				ASSERT_EQ(ours(points), opencvs(points))
					<< clip << " frame " << frame << " label " << l;
				++components;
				large += box.height > 65;
			}
		}
	});
	if (components == 0)
		GTEST_SKIP() << "no eval clips under " << test::data_dir() << " (HANDTRACK_DATA)";
	// The sets cv::convexHull takes from the heap for are among them.
	EXPECT_GT(large, 20);
}
