#include "handtrack/template_match.hpp"

#include "test_data.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <cstdint>
#include <random>
#include <vector>

using namespace handtrack;

namespace
{

// The coefficient by its definition: deviations from the means, in double.
TemplateMatch by_definition(const cv::Mat &image, const cv::Mat &templ)
{
	const double tm = cv::mean(templ)[0];
	TemplateMatch best{-2.0, {0, 0}};
	for (int oy = 0; oy + templ.rows <= image.rows; ++oy)
		for (int ox = 0; ox + templ.cols <= image.cols; ++ox) {
			const cv::Mat w = image(cv::Rect(ox, oy, templ.cols, templ.rows));
			const double wm = cv::mean(w)[0];
			double cross = 0, ww = 0, tt = 0;
			for (int y = 0; y < templ.rows; ++y)
				for (int x = 0; x < templ.cols; ++x) {
					const double a = w.at<uchar>(y, x) - wm;
					const double b = templ.at<uchar>(y, x) - tm;
					cross += a * b;
					ww += a * a;
					tt += b * b;
				}
			if (tt == 0)
				return {1.0, {0, 0}}; // OpenCV's convention for a flat template
			const double score = ww > 0 ? cross / std::sqrt(ww * tt) : 0.0;
			if (score > best.score)
				best = {score, {ox, oy}};
		}
	return best;
}

// The vector kernels this build and CPU have, and the scalar oracle.
std::vector<Isa> vector_isas()
{
	std::vector<Isa> out;
	for (Isa isa : {Isa::Scalar, Isa::Sse2, Isa::Avx2, Isa::Neon})
		if (isa_available(isa))
			out.push_back(isa);
	return out;
}

// Every placement's sum of products, one multiply at a time in 64 bits.
cv::Mat cross_by_definition(const cv::Mat &image, const cv::Mat &templ)
{
	cv::Mat out(image.rows - templ.rows + 1, image.cols - templ.cols + 1, CV_64F);
	for (int oy = 0; oy < out.rows; ++oy)
		for (int ox = 0; ox < out.cols; ++ox) {
			std::int64_t c = 0;
			for (int y = 0; y < templ.rows; ++y)
				for (int x = 0; x < templ.cols; ++x)
					c += std::int64_t(image.at<uchar>(oy + y, ox + x)) *
					     templ.at<uchar>(y, x);
			out.at<double>(oy, ox) = double(c);
		}
	return out;
}

} // namespace

// The kernels put a placement in each lane, in blocks of up to eight vectors with a tail
// block of the rest, and two template columns in each multiply: every count of placements
// from 1 to past two full blocks, odd and even template widths, templates narrower than a
// vector, and one of more than 66,051 pixels of 255 (the kernels' 32-bit sums then go in
// bands of rows) give the definition's sums exactly.
TEST(TemplateMatch, CrossTermsOfEveryKernelAreTheDefinitions)
{
	std::mt19937 rng(11);
	TemplateMatcher matcher;
	int cases = 0;
	for (int tw : {1, 2, 3, 7, 16, 17, 40}) {
		for (int nx = 1; nx <= 2 * 8 * 8 + 9; nx += (nx < 72 ? 1 : 7)) {
			const int th = 1 + int(rng() % 5), ny = 1 + int(rng() % 3);
			cv::Mat image(th + ny - 1, tw + nx - 1, CV_8U), templ(th, tw, CV_8U);
			cv::randu(image, 0, 256);
			cv::randu(templ, 0, 256);
			const cv::Mat expected = cross_by_definition(image, templ);
			for (Isa isa : vector_isas()) {
				cv::Mat got;
				ASSERT_TRUE(matcher.cross_terms(image, templ, got, isa));
				ASSERT_EQ(cv::norm(got, expected, cv::NORM_INF), 0.0)
					<< to_string(isa) << " tw " << tw << " nx " << nx;
			}
			++cases;
		}
	}
	// 270 x 250 = 67,500 pixels of 255: 67,500 x 65,025 = 4,389,187,500 > 2^32.
	const cv::Mat white(253, 275, CV_8U, cv::Scalar(255));
	const cv::Mat big(250, 270, CV_8U, cv::Scalar(255));
	for (Isa isa : vector_isas()) {
		cv::Mat got;
		ASSERT_TRUE(matcher.cross_terms(white, big, got, isa));
		ASSERT_EQ(got.size(), cv::Size(6, 4));
		for (int y = 0; y < got.rows; ++y)
			for (int x = 0; x < got.cols; ++x)
				ASSERT_EQ(got.at<double>(y, x), 4389187500.0) << to_string(isa);
	}
	EXPECT_GT(cases, 500);
}

TEST(TemplateMatch, ScoresByHand)
{
	// Template 1 2 / 3 4 (mean 2.5, deviations -1.5 -0.5 0.5 1.5, sum of squares 5).
	// Window at (0,0) is 2 4 / 6 8: twice the template, score 1. At (1,0) 4 0 / 8 0
	// (mean 3, deviations 1 -3 5 -3, sum of squares 44): cross -1.5 + 1.5 + 2.5 - 4.5 = -2,
	// score -2 / sqrt(5 * 44).
	const cv::Mat image = (cv::Mat_<uchar>(2, 3) << 2, 4, 0, 6, 8, 0);
	const cv::Mat templ = (cv::Mat_<uchar>(2, 2) << 1, 2, 3, 4);
	TemplateMatcher matcher;
	TemplateMatch m;
	ASSERT_TRUE(matcher.best(image, templ, m));
	EXPECT_DOUBLE_EQ(m.score, 1.0);
	EXPECT_EQ(m.at, cv::Point(0, 0));
	ASSERT_TRUE(matcher.best(image(cv::Rect(1, 0, 2, 2)), templ, m));
	EXPECT_DOUBLE_EQ(m.score, -2.0 / std::sqrt(5.0 * 44.0));
}

TEST(TemplateMatch, FlatScoresZeroAndBadShapesAreRefused)
{
	const cv::Mat flat(5, 5, CV_8U, cv::Scalar(9));
	const cv::Mat templ = (cv::Mat_<uchar>(2, 2) << 1, 2, 3, 4);
	TemplateMatcher matcher;
	TemplateMatch m;
	ASSERT_TRUE(matcher.best(flat, templ, m));
	EXPECT_EQ(m.score, 0.0);
	EXPECT_EQ(m.at, cv::Point(0, 0)); // the first placement of a tie
	ASSERT_TRUE(matcher.best(templ, cv::Mat(1, 2, CV_8U, cv::Scalar(3)), m));
	EXPECT_EQ(m.score, 1.0);
	EXPECT_FALSE(matcher.best(templ, flat, m));
	EXPECT_FALSE(matcher.best(flat, cv::Mat(), m));
	EXPECT_FALSE(matcher.best(cv::Mat(5, 5, CV_8UC3), templ, m));
	for (Isa isa : {Isa::Sse2, Isa::Avx2, Isa::Neon})
		if (!isa_available(isa)) {
			EXPECT_FALSE(matcher.best(flat, templ, m, isa)) << to_string(isa);
		}
}

// Grey hand-sized patches of real frames, searched for near where they were cut (as the
// tracker searches) after noise: the definition's best place and score (to 1e-9), and
// cv::matchTemplate's best score to 0.002, which OpenCV also gives our place (it correlates
// through a DFT in float, so its own best can sit elsewhere by less than that).
TEST(TemplateMatch, AgreesWithOpenCvOnRealFrames)
{
	int compared = 0;
	std::mt19937 rng(3);
	TemplateMatcher matcher(cv::Size(64, 64)); // grows for the larger windows
	test::for_eval_frames({10, 60}, [&](const std::string &clip, int index,
					    const cv::Mat &bgr) {
		cv::Mat grey;
		cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
		cv::Mat noisy(grey.size(), CV_8U);
		cv::randn(noisy, 0, 6);
		cv::add(grey, noisy, noisy);
		for (int size : {9, 24, 41}) {
			std::uniform_int_distribution<int> px(size, grey.cols - 3 * size),
				py(size, grey.rows - 3 * size);
			for (int k = 0; k < 3; ++k) {
				const cv::Rect box(px(rng), py(rng), size, size + 3);
				const cv::Mat templ = grey(box);
				const cv::Rect window(box.x - size / 2, box.y - size / 2, 2 * size,
						      2 * size + 3);
				const cv::Mat img = noisy(window);
				TemplateMatch ours;
				ASSERT_TRUE(matcher.best(img, templ, ours));
				// Every kernel scores from the same exact sums: the same match.
				for (Isa isa : vector_isas()) {
					TemplateMatch other;
					ASSERT_TRUE(matcher.best(img, templ, other, isa));
					EXPECT_EQ(other.score, ours.score) << to_string(isa) << box;
					EXPECT_EQ(other.at, ours.at) << to_string(isa) << box;
				}
				cv::Mat scores;
				cv::matchTemplate(img, templ, scores, cv::TM_CCOEFF_NORMED);
				double best;
				cv::Point at;
				cv::minMaxLoc(scores, nullptr, &best, nullptr, &at);
				const TemplateMatch exact = by_definition(img, templ);
				EXPECT_NEAR(ours.score, exact.score, 1e-9)
					<< clip << " " << index << box;
				EXPECT_EQ(ours.at, exact.at) << clip << " " << index << box;
				// Near-flat patches (a white wall, black bars) leave OpenCV's float
				// correlation mostly rounding: compare only where there is texture.
				cv::Scalar mean, sd;
				cv::meanStdDev(templ, mean, sd);
				if (sd[0] < 4.0)
					continue;
				EXPECT_NEAR(ours.score, best, 2e-3) << clip << " " << index << box;
				EXPECT_GE(scores.at<float>(ours.at), best - 2e-3)
					<< clip << " " << index << box;
				++compared;
			}
		}
	});
	if (compared == 0)
		GTEST_SKIP() << "no eval clips under " << test::data_dir() << "/eval/clips";
}
