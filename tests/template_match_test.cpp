#include "handtrack/template_match.hpp"

#include "test_data.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <random>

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

} // namespace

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
}

// Grey hand-sized patches of real frames, searched for near where they were cut (as the
// tracker searches) after noise: the definition's best place and score (to 1e-9), and
// cv::matchTemplate's best score to 0.002, which OpenCV also gives our place (it correlates
// through a DFT in float, so its own best can sit elsewhere by less than that).
TEST(TemplateMatch, AgreesWithOpenCvOnRealFrames)
{
	int compared = 0;
	std::mt19937 rng(3);
	TemplateMatcher matcher(64); // grows for the wider windows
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
