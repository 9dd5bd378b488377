#include "handtrack/report.hpp"

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using handtrack::ClipScore;
using handtrack::OverallScore;
using handtrack::ReportMeta;

namespace
{

// Per test and process, so parallel ctest runs never share a directory. Kept after a failure
// so the images can be looked at.
class ReportTest : public ::testing::Test
{
protected:
	void SetUp() override
	{
		const auto *info = ::testing::UnitTest::GetInstance()->current_test_info();
		std::string name = "handtrack_report_" + std::string(info->name()) + "_" +
				   std::to_string(getpid());
		root_ = fs::temp_directory_path() / name;
		fs::remove_all(root_);
	}
	void TearDown() override
	{
		if (!HasFailure())
			fs::remove_all(root_);
	}
	fs::path fresh_dir() const { return root_; }

private:
	fs::path root_;
};

std::string slurp(const fs::path &p)
{
	std::ifstream in(p, std::ios::binary);
	std::ostringstream s;
	s << in.rdbuf();
	return s.str();
}

// Loose hue tests: anti-aliasing blends the plot colours towards white at line edges.
bool blueish(const cv::Vec3b &px)
{
	return px[0] > 150 && px[2] < 110 && px[0] > px[1] + 50;
}
bool reddish(const cv::Vec3b &px)
{
	return px[2] > 150 && px[0] < 110 && px[2] > px[1] + 50;
}

int count_if_px(const cv::Mat &img, bool (*pred)(const cv::Vec3b &))
{
	int n = 0;
	for (int y = 0; y < img.rows; ++y)
		for (int x = 0; x < img.cols; ++x)
			n += pred(img.at<cv::Vec3b>(y, x)) ? 1 : 0;
	return n;
}

int count_non_white(const cv::Mat &img)
{
	int n = 0;
	for (int y = 0; y < img.rows; ++y)
		for (int x = 0; x < img.cols; ++x)
			n += img.at<cv::Vec3b>(y, x) != cv::Vec3b(255, 255, 255) ? 1 : 0;
	return n;
}

// 10 frames, radius 20. Right hand labelled throughout, estimate off by 5 px for frames 0..6
// and by 50 px for 7..9 (lambda 7/10). Left hand never labelled, but estimated in 0..5.
ClipScore demo_clip()
{
	ClipScore c;
	c.name = "demo clip/1";
	c.frames = 10;
	c.radius = 20.0;
	c.hands[0] = {10, 7};
	c.hands[1] = {0, 0};
	c.swaps = 1;
	c.labels.resize(10);
	c.estimates.resize(10);
	for (int f = 0; f < 10; ++f) {
		cv::Point2d ref(100 + 10 * f, 200 + 5 * f);
		c.labels[f].hand[0] = ref;
		c.estimates[f][0] = ref + cv::Point2d(f < 7 ? 5 : 50, 0);
		if (f < 6)
			c.estimates[f][1] = cv::Point2d(400 - 8 * f, 220 + 3 * f);
	}
	return c;
}

// Both hands labelled with gaps; right 10/10, left 4/5.
ClipScore both_clip()
{
	ClipScore c;
	c.name = "both";
	c.frames = 10;
	c.radius = 15.0;
	c.hands[0] = {10, 10};
	c.hands[1] = {5, 4};
	c.labels.resize(10);
	c.estimates.resize(10);
	for (int f = 0; f < 10; ++f) {
		c.labels[f].hand[0] = cv::Point2d(150 + 4 * f, 300 - 6 * f);
		c.estimates[f][0] = cv::Point2d(152 + 4 * f, 301 - 6 * f);
		if (f % 2 == 0) {
			c.labels[f].hand[1] = cv::Point2d(450 - 5 * f, 310 + 2 * f);
			c.estimates[f][1] = cv::Point2d(f == 8 ? 300 : 451 - 5 * f, 310 + 2 * f);
		}
	}
	return c;
}

// Nothing estimated or labelled: the baseline of legend and axes only.
ClipScore empty_clip()
{
	ClipScore c;
	c.name = "none";
	c.frames = 10;
	c.radius = 20.0;
	c.labels.resize(10);
	c.estimates.resize(10);
	return c;
}

ReportMeta meta()
{
	return {"T", "thesis", "/data/clips"};
}

OverallScore overall_of_three()
{
	OverallScore o;
	o.mean_lambda = (0.7 + 1.0 + 0.8) / 3.0;
	o.success_rate = 1.0 / 3.0;
	o.swaps = 1;
	o.evaluated_hands = 3;
	return o;
}

std::string line_containing(const std::string &text, const std::string &needle)
{
	std::istringstream in(text);
	for (std::string line; std::getline(in, line);)
		if (line.find(needle) != std::string::npos)
			return line;
	return {};
}

} // namespace

TEST_F(ReportTest, WritesMarkdownAndPlots)
{
	fs::path dir = fresh_dir() / "nested" / "out";
	std::vector<ClipScore> clips = {demo_clip(), both_clip(), empty_clip()};
	std::string error;
	ASSERT_TRUE(
		handtrack::write_report(dir.string(), meta(), clips, overall_of_three(), &error))
		<< error;

	for (const char *f : {"report.md", "lambda.png", "demo_clip_1_trajectory.png",
			      "both_trajectory.png", "none_trajectory.png"})
		EXPECT_TRUE(fs::is_regular_file(dir / f)) << f;

	std::string md = slurp(dir / "report.md");
	EXPECT_NE(md.find("mode T"), std::string::npos);
	EXPECT_NE(md.find("preset thesis"), std::string::npos);
	EXPECT_NE(md.find("/data/clips"), std::string::npos);
	EXPECT_NE(line_containing(md, "Mean lambda").find("0.833"), std::string::npos);
	EXPECT_NE(line_containing(md, "Success rate").find("0.333 (1 of 3 clips)"),
		  std::string::npos);
	EXPECT_NE(line_containing(md, "| Swaps |").find("| 1 |"), std::string::npos);
	EXPECT_NE(line_containing(md, "Evaluated hands").find("| 3 |"), std::string::npos);

	// Mean of the demo clip is exactly 0.7, which is not above the threshold.
	EXPECT_EQ(line_containing(md, "| demo clip/1 |"),
		  "| demo clip/1 | 10 | 20.0 | 0.700 (10) | - | 1 | no |");
	EXPECT_EQ(line_containing(md, "| both |"),
		  "| both | 10 | 15.0 | 1.000 (10) | 0.800 (5) | 0 | yes |");
	EXPECT_EQ(line_containing(md, "| none |"), "| none | 10 | 20.0 | - | - | 0 | no |");

	EXPECT_NE(md.find("](lambda.png)"), std::string::npos);
	EXPECT_NE(md.find("![Trajectories of demo clip/1](demo_clip_1_trajectory.png)"),
		  std::string::npos);
	EXPECT_NE(md.find("](both_trajectory.png)"), std::string::npos);
}

TEST_F(ReportTest, LambdaChartHasDocumentedSizeAndBars)
{
	fs::path dir = fresh_dir();
	std::vector<ClipScore> clips = {demo_clip(), both_clip(), empty_clip()};
	std::string error;
	ASSERT_TRUE(
		handtrack::write_report(dir.string(), meta(), clips, overall_of_three(), &error))
		<< error;
	cv::Mat chart = cv::imread((dir / "lambda.png").string(), cv::IMREAD_COLOR);
	ASSERT_FALSE(chart.empty());
	EXPECT_EQ(chart.cols, 900);
	EXPECT_EQ(chart.rows, 110 + 30 * 3);
	EXPECT_GT(count_if_px(chart, blueish), 500);
	EXPECT_GT(count_if_px(chart, reddish), 300);

	// Only the demo clip, whose left hand is never labelled: no red bar, so far fewer red
	// pixels than with the "both" clip (the legend swatch remains).
	fs::path dir2 = fresh_dir() / "single";
	ASSERT_TRUE(handtrack::write_report(dir2.string(), meta(), {demo_clip()}, {}, &error))
		<< error;
	cv::Mat single = cv::imread((dir2 / "lambda.png").string(), cv::IMREAD_COLOR);
	ASSERT_FALSE(single.empty());
	EXPECT_EQ(single.rows, 110 + 30);
	EXPECT_LT(count_if_px(single, reddish), count_if_px(chart, reddish) / 2);
}

TEST_F(ReportTest, TrajectoryPlotShowsBothHands)
{
	fs::path dir = fresh_dir();
	std::vector<ClipScore> clips = {demo_clip(), both_clip(), empty_clip()};
	std::string error;
	ASSERT_TRUE(
		handtrack::write_report(dir.string(), meta(), clips, overall_of_three(), &error))
		<< error;
	cv::Mat demo = cv::imread((dir / "demo_clip_1_trajectory.png").string(), cv::IMREAD_COLOR);
	cv::Mat both = cv::imread((dir / "both_trajectory.png").string(), cv::IMREAD_COLOR);
	cv::Mat none = cv::imread((dir / "none_trajectory.png").string(), cv::IMREAD_COLOR);
	ASSERT_FALSE(demo.empty());
	ASSERT_FALSE(both.empty());
	ASSERT_FALSE(none.empty());
	for (const cv::Mat *m : {&demo, &both, &none}) {
		EXPECT_EQ(m->cols, 900);
		EXPECT_EQ(m->rows, 500);
	}
	// The empty clip has legend, axes and title only; data must add coloured pixels on top.
	int base_blue = count_if_px(none, blueish), base_red = count_if_px(none, reddish);
	EXPECT_GT(count_if_px(demo, blueish), base_blue + 300);
	EXPECT_GT(count_if_px(demo, reddish), base_red + 50);  // left estimate only
	EXPECT_GT(count_if_px(both, reddish), base_red + 200); // left reference too
	EXPECT_GT(count_non_white(none), 2000); // axes and labels are drawn even without data
}

TEST_F(ReportTest, CollidingNamesGetDistinctFiles)
{
	fs::path dir = fresh_dir();
	ClipScore a = empty_clip(), b = empty_clip();
	a.name = "a b";
	b.name = "a_b";
	std::string error;
	ASSERT_TRUE(handtrack::write_report(dir.string(), meta(), {a, b}, {}, &error)) << error;
	EXPECT_TRUE(fs::is_regular_file(dir / "a_b_trajectory.png"));
	EXPECT_TRUE(fs::is_regular_file(dir / "a_b_2_trajectory.png"));
	std::string md = slurp(dir / "report.md");
	EXPECT_NE(md.find("(a_b_2_trajectory.png)"), std::string::npos);
}

TEST_F(ReportTest, UnwritableDirectoryFailsNamingThePath)
{
	fs::path base = fresh_dir();
	fs::create_directories(base);
	fs::path file = base / "plain_file";
	std::ofstream(file) << "not a directory\n";
	fs::path dir = file / "sub";
	std::string error;
	EXPECT_FALSE(handtrack::write_report(dir.string(), meta(), {demo_clip()}, {}, &error));
	EXPECT_NE(error.find(dir.string()), std::string::npos) << error;
	EXPECT_FALSE(handtrack::write_report(dir.string(), meta(), {}, {}, nullptr));
	// The path itself being a regular file is the same failure.
	error.clear();
	EXPECT_FALSE(handtrack::write_report(file.string(), meta(), {}, {}, &error));
	EXPECT_NE(error.find(file.string()), std::string::npos) << error;
}

TEST_F(ReportTest, DegenerateInputStillGivesImages)
{
	fs::path dir = fresh_dir();
	ClipScore zero; // no frames, no name: falls back to "clip"
	ClipScore one = empty_clip();
	one.name = "one";
	one.frames = 1;
	one.radius = 0.0;
	one.labels.resize(1);
	one.estimates.resize(1);
	one.labels[0].hand[0] = cv::Point2d(10, 20);
	one.estimates[0][1] = cv::Point2d(std::nan(""), 5); // not finite: drawn as a gap
	std::string error;
	ASSERT_TRUE(handtrack::write_report(dir.string(), meta(), {zero, one}, {}, &error))
		<< error;
	for (const char *f : {"clip_trajectory.png", "one_trajectory.png"}) {
		cv::Mat m = cv::imread((dir / f).string(), cv::IMREAD_COLOR);
		ASSERT_FALSE(m.empty()) << f;
		EXPECT_EQ(m.size(), cv::Size(900, 500)) << f;
	}
	fs::path empty_dir = dir / "no_clips";
	ASSERT_TRUE(handtrack::write_report(empty_dir.string(), meta(), {}, {}, &error)) << error;
	cv::Mat chart = cv::imread((empty_dir / "lambda.png").string(), cv::IMREAD_COLOR);
	ASSERT_FALSE(chart.empty());
	EXPECT_EQ(chart.size(), cv::Size(900, 140)); // one empty row
	EXPECT_TRUE(fs::is_regular_file(empty_dir / "report.md"));
}
