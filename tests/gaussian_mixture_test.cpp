#include "handtrack/gaussian_mixture.hpp"

#include "test_data.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/background_segm.hpp>

#include <cstring>
#include <random>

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

// Every ISA this build and CPU run, the scalar code first.
std::vector<Isa> available_isas()
{
	std::vector<Isa> isas;
	for (Isa isa : {Isa::Scalar, Isa::Sse2, Isa::Avx2, Isa::Neon})
		if (isa_available(isa))
			isas.push_back(isa);
	return isas;
}

// Our masks against cv::BackgroundSubtractorMOG2's, frame by frame over the start of each
// eval clip shrunk to 320 wide, on the tracker's schedule: learn (automatic rate) on even
// frames, classify only (rate 0) on odd ones; on every ISA.
void expect_opencv_masks(bool shadows, float var_threshold, int threads)
{
	const int frames = test::emulated() ? 12 : 60;
	std::vector<int> wanted;
	for (int i = 0; i < frames; ++i)
		wanted.push_back(i);
	std::string clip_now;
	const std::vector<Isa> isas = available_isas();
	std::vector<std::unique_ptr<GaussianMixtureBackground>> ours;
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
			ours.clear();
			for (Isa isa : isas)
				ours.push_back(std::make_unique<GaussianMixtureBackground>(
					p, small.size(), &pool, isa));
			theirs = cv::createBackgroundSubtractorMOG2(500, var_threshold, shadows);
		}
		const double rate = index % 2 == 0 ? -1.0 : 0.0;
		cv::Mat b;
		theirs->apply(small, b, rate);
		for (auto &model : ours) {
			cv::Mat a;
			model->apply(small, a, rate);
			ASSERT_EQ(cv::norm(a, b, cv::NORM_INF), 0)
				<< to_string(model->isa()) << ", " << clip << " frame " << index
				<< ": " << cv::countNonZero(a != b) << " pixels differ";
		}
		++compared;
	});
	if (compared == 0)
		GTEST_SKIP() << "no eval clips under " << test::data_dir() << "/eval/clips";
}

// The first frames of every eval clip, 320 wide, decoded once for all the tests below.
const std::vector<std::vector<cv::Mat>> &eval_clips()
{
	static const std::vector<std::vector<cv::Mat>> clips = [] {
		const int frames = test::emulated() ? 12 : 60;
		std::vector<int> wanted;
		for (int i = 0; i < frames; ++i)
			wanted.push_back(i);
		std::vector<std::vector<cv::Mat>> out;
		std::string now;
		test::for_eval_frames(
			wanted, [&](const std::string &clip, int, const cv::Mat &bgr) {
				if (clip != now) {
					now = clip;
					out.emplace_back();
				}
				cv::Mat small;
				cv::resize(bgr, small, cv::Size(320, bgr.rows * 320 / bgr.cols), 0,
					   0, cv::INTER_AREA);
				out.back().push_back(small);
			});
		return out;
	}();
	return clips;
}

// The first place the two models differ, or "" when they are the same bit for bit (NaN
// included).
std::string model_difference(const GaussianMixtureBackground &a, const GaussianMixtureBackground &b)
{
	const auto ma = a.model(), mb = b.model();
	if (ma.size() != mb.size())
		return "model sizes " + std::to_string(ma.size()) + " and " +
		       std::to_string(mb.size());
	for (size_t i = 0; i < ma.size(); ++i)
		if (std::memcmp(&ma[i], &mb[i], sizeof(float)) != 0)
			return "model float " + std::to_string(i) + ": " + std::to_string(ma[i]) +
			       " against " + std::to_string(mb[i]);
	const auto ua = a.modes_in_use(), ub = b.modes_in_use();
	if (ua.size() != ub.size() || !std::equal(ua.begin(), ua.end(), ub.begin()))
		return "modes in use differ";
	return "";
}

// Feeds the same frames to a scalar model and to one on isa, with rates[i % rates.size()],
// and expects the same masks and the same model after every frame.
void expect_same_as_scalar(Isa isa, const GaussianMixtureParams &p,
			   const std::vector<cv::Mat> &frames, const std::vector<double> &rates,
			   int threads, const std::string &what)
{
	ASSERT_FALSE(frames.empty());
	RowPool pool(threads);
	GaussianMixtureBackground scalar(p, frames[0].size(), &pool, Isa::Scalar);
	GaussianMixtureBackground vector(p, frames[0].size(), &pool, isa);
	cv::Mat a, b;
	for (size_t i = 0; i < frames.size(); ++i) {
		const double rate = rates[i % rates.size()];
		scalar.apply(frames[i], a, rate);
		vector.apply(frames[i], b, rate);
		ASSERT_EQ(cv::norm(a, b, cv::NORM_INF), 0)
			<< to_string(isa) << ", " << what << ", frame " << i << ": "
			<< cv::countNonZero(a != b) << " pixels differ";
		const std::string diff = model_difference(scalar, vector);
		ASSERT_EQ(diff, "") << to_string(isa) << ", " << what << ", frame " << i;
	}
}

// The eval clips through every vector ISA against the scalar code: whole frames, a
// continuous crop whose width leaves a tail of 5 pixels past the last group of 8, and a
// strided view into the frame (also with a tail); shadows on and off; the tracker's
// schedule (rate 0 every other frame) with a fixed rate now and then; one and two threads.
void expect_kernels_match_scalar_on_clips(bool shadows, int threads)
{
	const auto &clips = eval_clips();
	if (clips.empty())
		GTEST_SKIP() << "no eval clips under " << test::data_dir() << "/eval/clips";
	GaussianMixtureParams p;
	p.detect_shadows = shadows;
	const std::vector<double> rates = {-1, 0, -1, 0, 0.05, 0, -1, 0, -1, 0, 0.2, 0};
	int checked = 0;
	for (Isa isa : available_isas()) {
		if (isa == Isa::Scalar)
			continue;
		for (size_t c = 0; c < clips.size(); ++c) {
			const auto &clip = clips[c];
			std::vector<cv::Mat> tail, view;
			for (const cv::Mat &f : clip) {
				tail.push_back(f.colRange(3, 3 + 301).clone());
				view.push_back(f(cv::Rect(5, 2, 309, f.rows - 4)));
			}
			const std::string name = "clip " + std::to_string(c);
			expect_same_as_scalar(isa, p, clip, rates, threads, name + " whole");
			expect_same_as_scalar(isa, p, tail, rates, threads, name + " 301 wide");
			expect_same_as_scalar(isa, p, view, rates, threads, name + " strided view");
			if (::testing::Test::HasFatalFailure())
				return;
		}
		++checked;
	}
	if (checked == 0)
		GTEST_SKIP() << "no vector ISA on this build or CPU";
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

TEST(GaussianMixture, KernelsMatchScalarCodeOnClipsWithShadows)
{
	expect_kernels_match_scalar_on_clips(true, 1);
}

TEST(GaussianMixture, KernelsMatchScalarCodeOnClipsWithoutShadowsOnTwoThreads)
{
	expect_kernels_match_scalar_on_clips(false, 2);
}

// Noise from a few colours a pixel, so that modes fill up, get replaced at the back, bubble
// past equal weights and are pruned; various mixture counts, thresholds and rates (0 among
// them, and a cT that prunes hard); a width of 8 k + 5.
TEST(GaussianMixture, KernelsMatchScalarCodeOnNoise)
{
	std::mt19937 random(7);
	std::vector<cv::Mat> frames;
	const cv::Vec3b palette[] = {{10, 20, 30}, {200, 180, 160}, {0, 0, 0},
				     {90, 90, 90}, {12, 22, 28},    {255, 255, 255}};
	for (int i = 0; i < 120; ++i) {
		cv::Mat f(9, 37, CV_8UC3);
		for (int y = 0; y < f.rows; ++y)
			for (int x = 0; x < f.cols; ++x) {
				// More colours as it goes: the modes fill up.
				cv::Vec3b c = palette[random() % (2 + unsigned(i) / 30)];
				for (int ch = 0; ch < 3; ++ch)
					c[ch] = cv::saturate_cast<uchar>(int(c[ch]) +
									 int(random() % 9) - 4);
				f.at<cv::Vec3b>(y, x) = c;
			}
		frames.push_back(f);
	}
	const std::vector<double> rates = {-1, 0, 0.3, -1, 0.01, 0, 0.5, -1, 0.1};
	int checked = 0;
	for (Isa isa : available_isas()) {
		if (isa == Isa::Scalar)
			continue;
		for (int mixtures : {1, 2, 3, 5, 7})
			for (bool shadows : {true, false})
				for (float cT : {0.05f, 0.4f}) {
					GaussianMixtureParams p;
					p.mixtures = mixtures;
					p.detect_shadows = shadows;
					p.complexity_reduction = cT;
					p.var_threshold_gen = mixtures % 2 ? 9.0f : 3.0f;
					p.var_min = 1.0f;
					expect_same_as_scalar(
						isa, p, frames, rates, 1,
						"mixtures " + std::to_string(mixtures) +
							" shadows " + std::to_string(shadows) +
							" cT " + std::to_string(cT));
					if (::testing::Test::HasFatalFailure())
						return;
				}
		++checked;
	}
	if (checked == 0)
		GTEST_SKIP() << "no vector ISA on this build or CPU";
}

TEST(GaussianMixture, UnavailableIsaThrows)
{
	for (Isa isa : {Isa::Sse2, Isa::Avx2, Isa::Neon})
		if (!isa_available(isa)) {
			EXPECT_THROW(GaussianMixtureBackground(GaussianMixtureParams{},
							       cv::Size(8, 8), nullptr, isa),
				     std::invalid_argument);
		}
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
