#include "handtrack/gaussian_mixture.hpp"

#include "test_data.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/background_segm.hpp>

using namespace handtrack;

TEST(GaussianMixture, FirstFramesByHand)
{
	// Frame 1 starts one mode per pixel at its own colour: background nowhere (no weight
	// yet), but a shadow of itself (a = 1, distance 0), except black, which has no colour
	// to scale (OpenCV's division guard): 255.
	cv::Mat bgr(2, 2, CV_8UC3, cv::Scalar(40, 80, 120));
	bgr.at<cv::Vec3b>(1, 1) = {0, 0, 0};
	GaussianMixtureBackground model(GaussianMixtureParams{}, bgr.size(), nullptr);
	cv::Mat mask;
	model.apply(bgr, mask, -1);
	EXPECT_EQ(mask.at<uchar>(0, 0), 127);
	EXPECT_EQ(mask.at<uchar>(1, 1), 255);
	// Frame 2, the same: each pixel fits its mode, of weight 1 > 0: background.
	model.apply(bgr, mask, -1);
	EXPECT_EQ(cv::countNonZero(mask), 0);
	// A colour 100 levels off in each channel is 30000 / 15 variances away: foreground;
	// half the brightness of the mode (a = 0.5 >= tau, distance 0 after scaling): shadow.
	cv::Mat next = bgr.clone();
	next.at<cv::Vec3b>(0, 0) = {140, 180, 220};
	next.at<cv::Vec3b>(0, 1) = {20, 40, 60};
	model.apply(next, mask, 0);
	EXPECT_EQ(mask.at<uchar>(0, 0), 255);
	EXPECT_EQ(mask.at<uchar>(0, 1), 127);
	EXPECT_EQ(mask.at<uchar>(1, 0), 0);
}

namespace
{

// Our masks against cv::BackgroundSubtractorMOG2's, frame by frame over the start of each
// eval clip shrunk to 320 wide, on the tracker's schedule: learn (automatic rate) on even
// frames, classify only (rate 0) on odd ones.
void expect_opencv_masks(bool shadows, float var_threshold, int threads)
{
	const int frames = test::emulated() ? 12 : 60;
	std::vector<int> wanted;
	for (int i = 0; i < frames; ++i)
		wanted.push_back(i);
	std::string clip_now;
	std::unique_ptr<GaussianMixtureBackground> ours;
	cv::Ptr<cv::BackgroundSubtractorMOG2> theirs;
	RowPool pool(threads);
	int compared = 0;
	test::for_eval_frames(wanted, [&](const std::string &clip, int index, const cv::Mat &bgr) {
		cv::Mat small;
		cv::resize(bgr, small, cv::Size(320, bgr.rows * 320 / bgr.cols), 0, 0,
			   cv::INTER_AREA);
		if (clip != clip_now) {
			clip_now = clip;
			GaussianMixtureParams p;
			p.detect_shadows = shadows;
			p.var_threshold = var_threshold;
			ours = std::make_unique<GaussianMixtureBackground>(p, small.size(), &pool);
			theirs = cv::createBackgroundSubtractorMOG2(500, var_threshold, shadows);
		}
		const double rate = index % 2 == 0 ? -1.0 : 0.0;
		cv::Mat a, b;
		ours->apply(small, a, rate);
		theirs->apply(small, b, rate);
		ASSERT_EQ(cv::norm(a, b, cv::NORM_INF), 0)
			<< clip << " frame " << index << ": " << cv::countNonZero(a != b)
			<< " pixels differ";
		++compared;
	});
	if (compared == 0)
		GTEST_SKIP() << "no eval clips under " << test::data_dir() << "/eval/clips";
}

} // namespace

TEST(GaussianMixture, OpenCvsMasksWithShadows)
{
	expect_opencv_masks(true, 16.0f, 1);
}

TEST(GaussianMixture, OpenCvsMasksWithoutShadowsOnTwoThreads)
{
	expect_opencv_masks(false, 25.0f, 2);
}

TEST(GaussianMixture, ANewSizeStartsAfresh)
{
	GaussianMixtureBackground model(GaussianMixtureParams{}, cv::Size(4, 4), nullptr);
	cv::Mat mask;
	const cv::Mat grey(4, 4, CV_8UC3, cv::Scalar(50, 50, 50));
	model.apply(grey, mask, -1);
	model.apply(grey, mask, -1);
	EXPECT_EQ(cv::countNonZero(mask), 0);
	// Larger than the model was made for: reallocated, and the first frame again.
	const cv::Mat big(6, 8, CV_8UC3, cv::Scalar(50, 50, 50));
	model.apply(big, mask, -1);
	EXPECT_EQ(mask.size(), big.size());
	EXPECT_EQ(cv::countNonZero(mask == 127), 48);
}

TEST(RowPool, CoversEveryRowOnceInBands)
{
	for (int threads : {1, 2, 3, 5}) {
		RowPool pool(threads);
		for (int rows : {0, 1, 2, 7, 240}) {
			std::vector<int> hits(size_t(rows), 0);
			std::vector<int> band_of(size_t(rows), -1);
			auto body = [&](int band, int begin, int end) {
				for (int r = begin; r < end; ++r) {
					++hits[size_t(r)];
					band_of[size_t(r)] = band;
				}
			};
			pool.run(rows, body);
			for (int r = 0; r < rows; ++r) {
				EXPECT_EQ(hits[size_t(r)], 1) << threads << " " << rows << " " << r;
				if (r > 0) {
					EXPECT_GE(band_of[size_t(r)], band_of[size_t(r - 1)]);
				}
			}
			if (rows >= threads) { // every band got its share: rows * b / threads
				EXPECT_EQ(band_of.back(), threads - 1);
			}
		}
	}
}
