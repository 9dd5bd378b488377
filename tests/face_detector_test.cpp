// The face stage: the search around the known face (the fast kernels) against the
// whole-area search (the reference), on a rendered signer whose face box is known exactly,
// and on the real clips.
#include "handtrack/face_detector.hpp"
#include "handtrack/synthetic_scene.hpp"

#include "daemon_harness.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <cmath>

using namespace handtrack;

namespace
{

// The search around the known face as measured in docs/results/performance.md.
Config local_search()
{
	Config c = Config::defaults();
	c.face.search_margin_widths = 1.6;
	c.face.local_face_px = 40;
	c.face.local_size_ratio = 1.2;
	return c;
}

// Frame i of the basic scene at 320x240 (the default preset's processing size), and its grey.
void basic_frame(int i, cv::Mat &bgr, cv::Mat &grey, SceneTruth &truth)
{
	static const SyntheticScene scene("basic", {320, 240});
	scene.render(i, bgr, truth);
	cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
}

double centre_distance(const cv::Rect &a, const cv::Rect &b)
{
	return std::hypot(a.x + a.width / 2.0 - (b.x + b.width / 2.0),
			  a.y + a.height / 2.0 - (b.y + b.height / 2.0));
}

// The basic scene: its face never jumps, so after the first (whole-area) search every
// search is local, and each finds the face the scene drew, as the whole-area search does.
void expect_local_search_finds_the_face(const Config &c)
{
	FaceDetector fast(c.face, true), reference(c.face, false);
	std::string error;
	ASSERT_TRUE(fast.load(&error)) << error;
	ASSERT_TRUE(reference.load(&error)) << error;
	cv::Mat bgr, grey;
	SceneTruth truth;
	const int frames = 40;
	int found = 0;
	for (int i = 0; i < frames; ++i) {
		basic_frame(i, bgr, grey, truth);
		const FaceDetector::Result a = fast.process(bgr, grey);
		const FaceDetector::Result b = reference.process(bgr, grey);
		ASSERT_EQ(a.detected, b.detected) << "frame " << i;
		if (!a.detected)
			continue;
		++found;
		// Within a tenth of the drawn face's width of its centre, both of them.
		EXPECT_LE(centre_distance(*a.face, truth.face), 0.1 * truth.face.width)
			<< "frame " << i;
		EXPECT_LE(centre_distance(*b.face, truth.face), 0.1 * truth.face.width)
			<< "frame " << i;
		// The cascade's box is its own (larger than the drawn face): the same as the
		// whole-area search's, to a tenth.
		EXPECT_NEAR(a.face->width, b.face->width, 0.1 * b.face->width) << "frame " << i;
	}
	EXPECT_EQ(found, frames);
	EXPECT_EQ(fast.full_searches(), 1);
	EXPECT_EQ(fast.local_searches(), frames - 1);
	EXPECT_EQ(reference.full_searches(), frames);
	EXPECT_EQ(reference.local_searches(), 0);
}

TEST(FaceDetector, SearchesAroundTheKnownFaceAndFindsWhatTheWholeAreaSearchFinds)
{
	expect_local_search_finds_the_face(local_search());
}

// search_margin_widths = 0: the whole area, but only sizes near the known face's (a margin
// of 0 once made the region empty and crashed the cascade's resize).
TEST(FaceDetector, WithoutAMarginSearchesTheWholeAreaForSizesNearTheFace)
{
	Config c = local_search();
	c.face.search_margin_widths = 0.0;
	expect_local_search_finds_the_face(c);
}

// local_interval = 3: around a known face the cascade runs on every third frame; in
// between the face is held (not detected, so the skin model does not learn).
TEST(FaceDetector, AroundAKnownFaceRunsEveryLocalIntervalFrames)
{
	Config c = local_search();
	c.face.local_interval = 3;
	FaceDetector fast(c.face, true);
	std::string error;
	ASSERT_TRUE(fast.load(&error)) << error;
	cv::Mat bgr, grey;
	SceneTruth truth;
	for (int i = 0; i < 9; ++i) {
		basic_frame(i, bgr, grey, truth);
		const FaceDetector::Result r = fast.process(bgr, grey);
		EXPECT_EQ(r.detected, i % 3 == 0) << "frame " << i;
		EXPECT_TRUE(r.face.has_value()) << "frame " << i;
	}
	EXPECT_EQ(fast.full_searches(), 1);  // frame 0
	EXPECT_EQ(fast.local_searches(), 2); // frames 3 and 6
}

// Once the known face is older than relocate_after_frames, the jump rule is off and the
// search covers the whole area again: a face that left is looked for everywhere.
TEST(FaceDetector, SearchesTheWholeAreaAgainOnceTheFaceIsLongGone)
{
	Config c = local_search();
	c.face.hold_frames = 100;
	c.face.relocate_after_frames = 5;
	FaceDetector fast(c.face, true);
	std::string error;
	ASSERT_TRUE(fast.load(&error)) << error;
	cv::Mat bgr, grey;
	SceneTruth truth;
	basic_frame(0, bgr, grey, truth);
	ASSERT_TRUE(fast.process(bgr, grey).detected);
	const cv::Mat blank(grey.size(), CV_8U, cv::Scalar(128));
	for (int i = 0; i < 8; ++i)
		EXPECT_FALSE(fast.process(bgr, blank).detected);
	// 1 whole-area search, 6 local ones (misses 1..6: since_seen 0..5 <= 5), then whole.
	EXPECT_EQ(fast.local_searches(), 6);
	EXPECT_EQ(fast.full_searches(), 3);
}

// The real clips at the default preset's 320 px: the local search finds a face on every
// frame where the whole-area search does, to within 1 frame in 20, at the same place.
TEST(FaceDetector, AgreesWithTheWholeAreaSearchOnTheRealClips)
{
	const std::filesystem::path clip =
		handtrack::test::data_dir() / "eval/clips/ppl_sgb_example.mp4";
	if (!std::filesystem::exists(clip))
		GTEST_SKIP() << "no real clip at " << clip << " (set HANDTRACK_DATA)";
	const Config c = local_search();
	FaceDetector fast(c.face, true), reference(c.face, false);
	std::string error;
	ASSERT_TRUE(fast.load(&error)) << error;
	ASSERT_TRUE(reference.load(&error)) << error;
	cv::VideoCapture cap(clip.string());
	ASSERT_TRUE(cap.isOpened());
	cv::Mat frame, bgr, grey;
	int both = 0, only_one = 0, frames = 0;
	while (cap.read(frame) && frames < 80) {
		++frames;
		cv::resize(frame, bgr, cv::Size(320, 240), 0, 0, cv::INTER_AREA);
		cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
		const FaceDetector::Result a = fast.process(bgr, grey);
		const FaceDetector::Result b = reference.process(bgr, grey);
		if (a.detected && b.detected) {
			++both;
			EXPECT_LE(centre_distance(*a.face, *b.face), 0.1 * b.face->width)
				<< "frame " << frames;
		} else if (a.detected != b.detected) {
			++only_one;
		}
	}
	EXPECT_EQ(frames, 80);
	EXPECT_GE(both, 70);
	EXPECT_LE(only_one, 4);
	EXPECT_GE(fast.local_searches(), 75);
}

// The default preset leaves the local search off: the fast kernels' detector then searches
// the whole area every time, as the reference does.
TEST(FaceDetector, TheDefaultPresetSearchesTheWholeArea)
{
	const Config c = Config::defaults();
	FaceDetector fast(c.face, true);
	std::string error;
	ASSERT_TRUE(fast.load(&error)) << error;
	cv::Mat bgr, grey;
	SceneTruth truth;
	for (int i = 0; i < 3; ++i) {
		basic_frame(i, bgr, grey, truth);
		EXPECT_TRUE(fast.process(bgr, grey).detected);
	}
	EXPECT_EQ(fast.full_searches(), 3);
	EXPECT_EQ(fast.local_searches(), 0);
}

} // namespace
