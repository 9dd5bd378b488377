// The dynamic skin model (ALGORITHM.md section 1, step 2) with the thesis
// preset: 30 hue bins over 0..180 (6 hue values a bin), 32 saturation bins
// over 0..256 (8 a bin), disc radius 0.2 x face width, threshold 200, no
// smoothing and no Bayes ratio. Bins below are worked out as h / 6, s / 8.
#include "handtrack/colour_bins.hpp"
#include "handtrack/config.hpp"
#include "handtrack/skin_model.hpp"

#include "test_data.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <random>

using handtrack::Config;
using handtrack::SkinConfig;
using handtrack::SkinModel;

namespace
{

SkinConfig thesis_skin()
{
	return Config::thesis().skin;
}

// Colours as (h, s, v). A: bins (12/6, 200/8) = (2, 25), the first value of
// both bins. B: (35/6, 103/8) = (5, 12), the last value of both bins (so an
// off-by-one in the binning moves A or B). C (background): (100/6, 50/8) =
// (16, 6). D (leftover disc pixels): (150/6, 240/8) = (25, 30). A2 differs from
// A but shares its bin: (13/6, 207/8) = (2, 25).
const cv::Vec3b kA(12, 200, 200), kB(35, 103, 180), kC(100, 50, 90), kD(150, 240, 120);
const cv::Vec3b kA2(13, 207, 60);

// The face box used throughout: centre (20 + 50/2, 10 + 60/2) = (45, 40),
// disc radius round(0.2 x 50) = 10.
const cv::Rect kFace(20, 10, 50, 60);
const cv::Point kNose(45, 40);
constexpr int kRadius = 10;

struct DiscCounts {
	int a = 0, b = 0, d = 0;
};

// Paints the disc pixels (as OpenCV's filled circle rasterises them; the disc
// is the reference primitive, not the code under test) so that of every four
// consecutive disc pixels three are A and one is B; the N mod 4 leftover
// pixels are D. Everything outside the disc is C.
cv::Mat make_face_image(DiscCounts &counts)
{
	cv::Mat hsv(100, 120, CV_8UC3, cv::Scalar(kC[0], kC[1], kC[2]));
	cv::Mat disc = cv::Mat::zeros(hsv.size(), CV_8U);
	cv::circle(disc, kNose, kRadius, cv::Scalar(255), cv::FILLED);
	const int n = cv::countNonZero(disc);
	const int full = n - n % 4;
	int i = 0;
	for (int y = 0; y < hsv.rows; ++y)
		for (int x = 0; x < hsv.cols; ++x) {
			if (!disc.at<uchar>(y, x))
				continue;
			cv::Vec3b &p = hsv.at<cv::Vec3b>(y, x);
			if (i >= full) {
				p = kD;
				++counts.d;
			} else if (i % 4 == 3) {
				p = kB;
				++counts.b;
			} else {
				p = kA;
				++counts.a;
			}
			++i;
		}
	return hsv;
}

} // namespace

TEST(SkinModelTest, SampleDiscGeometry)
{
	cv::Point c;
	int r;
	SkinModel::sample_disc(kFace, 0.2, c, r);
	EXPECT_EQ(c, kNose);
	EXPECT_EQ(r, kRadius);
	// Odd sizes: centre (20 + 51/2, 10 + 61/2) = (45, 40) in integer pixels.
	SkinModel::sample_disc(cv::Rect(20, 10, 51, 61), 0.2, c, r);
	EXPECT_EQ(c, cv::Point(45, 40));
	// Radius rounds to nearest: 0.2 x 52 = 10.4 -> 10, 0.2 x 53 = 10.6 -> 11,
	// 0.2 x 37 = 7.4 -> 7, 0.2 x 38 = 7.6 -> 8.
	SkinModel::sample_disc(cv::Rect(0, 0, 52, 52), 0.2, c, r);
	EXPECT_EQ(r, 10);
	SkinModel::sample_disc(cv::Rect(0, 0, 53, 53), 0.2, c, r);
	EXPECT_EQ(r, 11);
	SkinModel::sample_disc(cv::Rect(0, 0, 37, 37), 0.2, c, r);
	EXPECT_EQ(r, 7);
	SkinModel::sample_disc(cv::Rect(0, 0, 38, 38), 0.2, c, r);
	EXPECT_EQ(r, 8);
	// A tiny face still samples at least one pixel: 0.2 x 2 = 0.4 -> 0 -> 1.
	SkinModel::sample_disc(cv::Rect(0, 0, 2, 2), 0.2, c, r);
	EXPECT_EQ(r, 1);
}

TEST(SkinModelTest, HistogramFromKnownDisc)
{
	DiscCounts counts;
	const cv::Mat hsv = make_face_image(counts);
	ASSERT_EQ(counts.a, 3 * counts.b);
	ASSERT_GT(counts.b, 0);

	SkinModel model(thesis_skin());
	EXPECT_FALSE(model.ready());
	ASSERT_TRUE(model.learn(hsv, kFace));
	EXPECT_TRUE(model.ready());
	const cv::Mat &hist = model.histogram();
	ASSERT_EQ(hist.type(), CV_32F);
	ASSERT_EQ(hist.rows, 30);
	ASSERT_EQ(hist.cols, 32);
	// Normalised so that the largest bin is 255: A holds 3 parts, B 1 part,
	// so B = 255 / 3 = 85 exactly; D holds d pixels against A's a.
	EXPECT_FLOAT_EQ(hist.at<float>(2, 25), 255.0f);
	EXPECT_FLOAT_EQ(hist.at<float>(5, 12), 85.0f);
	EXPECT_NEAR(hist.at<float>(25, 30), 255.0 * counts.d / counts.a, 1e-3);
	// Nothing outside the disc was sampled: the background bin is empty, and
	// so is every other bin.
	EXPECT_FLOAT_EQ(hist.at<float>(16, 6), 0.0f);
	const double expected_sum = 255.0 + 85.0 + 255.0 * counts.d / counts.a;
	EXPECT_NEAR(cv::sum(hist)[0], expected_sum, 1e-3);
}

TEST(SkinModelTest, SegmentKnownColours)
{
	DiscCounts counts;
	const cv::Mat face = make_face_image(counts);
	SkinModel model(thesis_skin());
	ASSERT_TRUE(model.learn(face, kFace));

	// One row of probe colours.
	cv::Mat probe(1, 5, CV_8UC3);
	probe.at<cv::Vec3b>(0, 0) = kA;
	probe.at<cv::Vec3b>(0, 1) = kB;
	probe.at<cv::Vec3b>(0, 2) = kC;
	probe.at<cv::Vec3b>(0, 3) = kA2;
	probe.at<cv::Vec3b>(0, 4) = kD;
	cv::Mat prob, mask;
	model.segment(probe, prob, mask);
	ASSERT_EQ(prob.type(), CV_8U);
	ASSERT_EQ(mask.type(), CV_8U);
	EXPECT_EQ(prob.at<uchar>(0, 0), 255);
	EXPECT_EQ(prob.at<uchar>(0, 1), 85);
	EXPECT_EQ(prob.at<uchar>(0, 2), 0);
	EXPECT_EQ(prob.at<uchar>(0, 3), 255); // same bin as A
	EXPECT_EQ(prob.at<uchar>(0, 4), cvRound(255.0 * counts.d / counts.a));
	// Threshold 200: only the 255 bin is skin.
	EXPECT_EQ(mask.at<uchar>(0, 0), 255);
	EXPECT_EQ(mask.at<uchar>(0, 1), 0);
	EXPECT_EQ(mask.at<uchar>(0, 2), 0);
	EXPECT_EQ(mask.at<uchar>(0, 3), 255);
	EXPECT_EQ(mask.at<uchar>(0, 4), 0);
}

// A bin at exactly the threshold is not skin: "255 where prob > threshold",
// as cv::threshold(THRESH_BINARY) has it. Of every 91 disc pixels 51 are A and
// 40 are B, so B's bin is 255 x 40/51 = 200 exactly; the leftover pixels are D.
TEST(SkinModelTest, ThresholdIsStrict)
{
	cv::Mat hsv(100, 120, CV_8UC3, cv::Scalar(kC[0], kC[1], kC[2]));
	cv::Mat disc = cv::Mat::zeros(hsv.size(), CV_8U);
	cv::circle(disc, kNose, kRadius, cv::Scalar(255), cv::FILLED);
	const int n = cv::countNonZero(disc), full = n - n % 91;
	ASSERT_GE(full, 91);
	int i = 0;
	for (int y = 0; y < hsv.rows; ++y)
		for (int x = 0; x < hsv.cols; ++x)
			if (disc.at<uchar>(y, x)) {
				hsv.at<cv::Vec3b>(y, x) = i >= full ? kD : i % 91 < 51 ? kA : kB;
				++i;
			}
	SkinModel model(thesis_skin());
	ASSERT_TRUE(model.learn(hsv, kFace));
	EXPECT_NEAR(model.histogram().at<float>(5, 12), 200.0f, 1e-3);
	cv::Mat probe(1, 2, CV_8UC3), prob, mask;
	probe.at<cv::Vec3b>(0, 0) = kA;
	probe.at<cv::Vec3b>(0, 1) = kB;
	model.segment(probe, prob, mask);
	EXPECT_EQ(prob.at<uchar>(0, 0), 255);
	EXPECT_EQ(prob.at<uchar>(0, 1), 200);
	EXPECT_EQ(mask.at<uchar>(0, 0), 255);
	EXPECT_EQ(mask.at<uchar>(0, 1), 0);
}

// Bin edges: hue 11 is bin 1 and 12 bin 2; saturation 199 is bin 24, 200 bin 25.
TEST(SkinModelTest, BinEdges)
{
	DiscCounts counts;
	const cv::Mat face = make_face_image(counts);
	SkinModel model(thesis_skin());
	ASSERT_TRUE(model.learn(face, kFace));
	cv::Mat probe(1, 4, CV_8UC3);
	probe.at<cv::Vec3b>(0, 0) = cv::Vec3b(17, 207, 100); // (2, 25): A's bin
	probe.at<cv::Vec3b>(0, 1) = cv::Vec3b(11, 200, 100); // (1, 25)
	probe.at<cv::Vec3b>(0, 2) = cv::Vec3b(12, 199, 100); // (2, 24)
	probe.at<cv::Vec3b>(0, 3) = cv::Vec3b(18, 200, 100); // (3, 25)
	cv::Mat prob, mask;
	model.segment(probe, prob, mask);
	EXPECT_EQ(prob.at<uchar>(0, 0), 255);
	EXPECT_EQ(prob.at<uchar>(0, 1), 0);
	EXPECT_EQ(prob.at<uchar>(0, 2), 0);
	EXPECT_EQ(prob.at<uchar>(0, 3), 0);
}

// The face box partly outside the frame or entirely outside it.
TEST(SkinModelTest, LearnRejectsFaceOutsideImage)
{
	const cv::Mat hsv(40, 40, CV_8UC3, cv::Scalar(kA[0], kA[1], kA[2]));
	SkinModel model(thesis_skin());
	EXPECT_FALSE(model.learn(hsv, cv::Rect(100, 100, 20, 20)));
	EXPECT_FALSE(model.ready());
	cv::Mat prob, mask;
	model.segment(hsv, prob, mask);
	EXPECT_EQ(cv::countNonZero(prob), 0); // not ready: nothing is skin
	EXPECT_EQ(cv::countNonZero(mask), 0);
}

// segment() must be the back-projection OpenCV itself computes from the same
// histogram: uniform ranges H [0, 180), S [0, 256), saturating to 8 bits.
TEST(SkinModelTest, SegmentMatchesCalcBackProject)
{
	std::mt19937 rng(7);
	std::uniform_int_distribution<int> hue(0, 179), sat(0, 255), val(0, 255);
	cv::Mat face(100, 120, CV_8UC3);
	for (int y = 0; y < face.rows; ++y)
		for (int x = 0; x < face.cols; ++x)
			// A narrow hue band and a wide saturation spread give many bins of
			// many different heights.
			face.at<cv::Vec3b>(y, x) = cv::Vec3b(uchar(5 + hue(rng) % 24),
							     uchar(sat(rng)), uchar(val(rng)));
	SkinModel model(thesis_skin());
	ASSERT_TRUE(model.learn(face, kFace));

	cv::Mat img(64, 80, CV_8UC3);
	for (int y = 0; y < img.rows; ++y)
		for (int x = 0; x < img.cols; ++x)
			img.at<cv::Vec3b>(y, x) =
				y < 32 ? cv::Vec3b(uchar(hue(rng)), uchar(sat(rng)),
						   uchar(val(rng)))
				       : face.at<cv::Vec3b>(y + 30, x + 20);
	cv::Mat prob, mask;
	model.segment(img, prob, mask);

	const int channels[] = {0, 1};
	const float h_range[] = {0.0f, 180.0f}, s_range[] = {0.0f, 256.0f};
	const float *ranges[] = {h_range, s_range};
	cv::Mat hist = model.histogram().clone();
	cv::Mat expected;
	cv::calcBackProject(&img, 1, channels, hist, expected, ranges, 1.0, true);
	ASSERT_EQ(expected.size(), prob.size());
	EXPECT_EQ(cv::countNonZero(expected != prob), 0);
	// The lower half comes from the face's colour distribution, so the
	// comparison covered many non-zero bins, not only empty ones.
	EXPECT_GT(cv::countNonZero(prob.rowRange(32, 64)), 500);

	cv::Mat expected_mask;
	cv::threshold(expected, expected_mask, 200, 255, cv::THRESH_BINARY);
	EXPECT_EQ(cv::countNonZero(expected_mask != mask), 0);
	EXPECT_GT(cv::countNonZero(mask), 0);
}

// The thesis preset replaces the model on each face (model_update_rate 1):
// learning a second, different disc forgets the first.
TEST(SkinModelTest, RelearningReplacesModel)
{
	DiscCounts counts;
	const cv::Mat first = make_face_image(counts);
	const cv::Mat second(100, 120, CV_8UC3, cv::Scalar(kC[0], kC[1], kC[2]));
	SkinModel model(thesis_skin());
	ASSERT_TRUE(model.learn(first, kFace));
	ASSERT_TRUE(model.learn(second, kFace));
	EXPECT_FLOAT_EQ(model.histogram().at<float>(16, 6), 255.0f);
	EXPECT_FLOAT_EQ(model.histogram().at<float>(2, 25), 0.0f);
	EXPECT_FLOAT_EQ(model.histogram().at<float>(5, 12), 0.0f);
}

// The fast kernels' histogram arithmetic (loops over buffers made at construction) against
// the reference's (cv::GaussianBlur, matrix expressions), with the default preset's blur,
// Bayes ratio and model update, over real frames: the same histogram to float rounding,
// and the same probability and mask images.
TEST(SkinModelTest, FastHistogramArithmeticAgreesWithTheReference)
{
	const SkinConfig skin = Config::defaults().skin;
	ASSERT_GT(skin.histogram_blur_sigma, 0.0);
	ASSERT_TRUE(skin.background_ratio);
	SkinModel fast(skin, handtrack::Kernels::Fast), reference(skin);
	handtrack::ColourBinner binner(handtrack::SkinBinning::from(skin), cv::Size(640, 480));
	std::vector<std::int32_t> counts(size_t(binner.binning().bin_count()));
	int frames = 0;
	handtrack::test::for_eval_frames({0, 10, 20, 30}, [&](const std::string &clip, int index,
							      const cv::Mat &bgr) {
		cv::Mat small, grey, bins;
		cv::resize(bgr, small, cv::Size(320, bgr.rows * 320 / bgr.cols), 0, 0,
			   cv::INTER_AREA);
		ASSERT_TRUE(binner.convert(small, grey, bins, counts));
		// A box in the upper middle, where the eval clips' faces are.
		const cv::Rect face(small.cols / 2 - 30, small.rows / 8, 60, 70);
		fast.learn_bins(bins, face);
		reference.learn_bins(bins, face);
		fast.observe_counts(counts);
		reference.observe_counts(counts);
		ASSERT_EQ(fast.ready(), reference.ready());
		if (!fast.ready())
			return;
		EXPECT_LE(cv::norm(fast.histogram(), reference.histogram(), cv::NORM_INF), 1e-3)
			<< clip << " frame " << index;
		cv::Mat rp, rm;
		reference.segment_bins(bins, rp, rm, handtrack::Isa::Scalar);
		// Every ISA's back-projection, through either of the model's tables.
		for (handtrack::Isa isa : {handtrack::Isa::Scalar, handtrack::Isa::Sse2,
					   handtrack::Isa::Avx2, handtrack::Isa::Neon}) {
			if (!handtrack::isa_available(isa))
				continue;
			cv::Mat fp, fm;
			fast.segment_bins(bins, fp, fm, isa);
			EXPECT_EQ(cv::norm(fp, rp, cv::NORM_INF), 0)
				<< clip << " frame " << index << " " << handtrack::to_string(isa);
			EXPECT_EQ(cv::norm(fm, rm, cv::NORM_INF), 0)
				<< clip << " frame " << index << " " << handtrack::to_string(isa);
		}
		++frames;
	});
	if (frames == 0)
		GTEST_SKIP() << "no eval clips under " << handtrack::test::data_dir()
			     << "/eval/clips";
}
