#include "handtrack/mask_fill.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <random>
#include <vector>

using namespace handtrack;

TEST(MaskFill, FillsAViewAndNothingAroundIt)
{
	cv::Mat whole(10, 12, CV_8U, cv::Scalar(7));
	cv::Mat view = whole(cv::Rect(2, 3, 6, 4)); // rows padded by the parent's width
	fill_mask(view, 200);
	int inside = 0, outside_changed = 0;
	for (int y = 0; y < whole.rows; ++y)
		for (int x = 0; x < whole.cols; ++x) {
			const bool in = cv::Rect(2, 3, 6, 4).contains({x, y});
			inside += in && whole.at<uchar>(y, x) == 200;
			outside_changed += !in && whole.at<uchar>(y, x) != 7;
		}
	EXPECT_EQ(inside, 24);
	EXPECT_EQ(outside_changed, 0);
}

TEST(MaskFill, ClearWhereZeroesOnlyThere)
{
	cv::Mat m(2, 3, CV_8U, cv::Scalar(9));
	const cv::Mat where = (cv::Mat_<uchar>(2, 3) << 0, 1, 0, 255, 0, 0);
	clear_where(m, where);
	const cv::Mat want = (cv::Mat_<uchar>(2, 3) << 9, 0, 9, 0, 9, 9);
	EXPECT_EQ(cv::norm(m, want, cv::NORM_INF), 0);
}

TEST(MaskFill, TriangleByHand)
{
	// The rows between the edges, and the outline's 8-connected lines: the hypotenuse
	// from (4, 0) to (0, 4) steps one pixel diagonally per row.
	cv::Mat m(6, 6, CV_8U, cv::Scalar(0));
	const std::vector<cv::Point> tri = {{0, 0}, {4, 0}, {0, 4}};
	fill_convex_polygon(m, tri);
	const cv::Mat want = (cv::Mat_<uchar>(6, 6) << 1, 1, 1, 1, 1, 0,            //
			      1, 1, 1, 1, 0, 0, 1, 1, 1, 0, 0, 0, 1, 1, 0, 0, 0, 0, //
			      1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0);
	EXPECT_EQ(cv::norm(m, want * 255, cv::NORM_INF), 0);
}

TEST(MaskFill, ConvexPolygonsAreOpenCvsPixels)
{
	// Hulls of 1 to 12 random points, half reaching past the mask's border.
	std::mt19937 rng(5);
	std::uniform_int_distribution<int> inside(0, 63), wide(-40, 103), count(1, 12);
	for (int trial = 0; trial < 4000; ++trial) {
		std::vector<cv::Point> pts(size_t(count(rng)));
		for (cv::Point &p : pts)
			p = trial % 2 ? cv::Point(wide(rng), wide(rng))
				      : cv::Point(inside(rng), inside(rng));
		std::vector<cv::Point> hull;
		cv::convexHull(pts, hull);
		cv::Mat ours(64, 64, CV_8U, cv::Scalar(0)), theirs = ours.clone();
		fill_convex_polygon(ours, hull);
		cv::fillConvexPoly(theirs, hull, cv::Scalar(255));
		ASSERT_EQ(cv::norm(ours, theirs, cv::NORM_INF), 0) << "trial " << trial;
	}
}

TEST(MaskFill, EllipsesAreOpenCvsPixels)
{
	// Centres inside and beyond a 320x240 mask, axes 0 to 200 (0 is a line or a point),
	// angles past a full turn either way, each through the Point2d / Size2d conversion
	// the tracker's callers make.
	std::mt19937 rng(9);
	std::uniform_real_distribution<double> x(-60, 380), y(-60, 300), axis(0, 200),
		angle(-400, 400), small(0, 6);
	for (int trial = 0; trial < 6000; ++trial) {
		const cv::Point2d c(x(rng), y(rng));
		const cv::Size2d axes = trial % 3 ? cv::Size2d(axis(rng), axis(rng))
						  : cv::Size2d(small(rng), small(rng));
		const double deg = angle(rng);
		cv::Mat ours(240, 320, CV_8U, cv::Scalar(0)), theirs = ours.clone();
		fill_ellipse(ours, cv::Point(c), cv::Size(axes), deg);
		cv::ellipse(theirs, c, axes, deg, 0, 360, cv::Scalar(255), cv::FILLED);
		ASSERT_EQ(cv::norm(ours, theirs, cv::NORM_INF), 0)
			<< "trial " << trial << " " << c << " " << axes << " " << deg;
	}
}
