// The fast kernels (fused colour bins, run-length labelling) against the reference build of
// the same method (Config::kernels = reference: cv::cvtColor, the HSV loops,
// cv::connectedComponentsWithStats): with the face searched the same way, every frame's
// result and every intermediate mask must be the same, bit for bit, in every mode and
// preset, on rendered scenes and on a real clip.
#include "handtrack/synthetic_scene.hpp"
#include "handtrack/tracker.hpp"

#include "daemon_harness.hpp"

#include <gtest/gtest.h>
#include <opencv2/videoio.hpp>

#include <string>
#include <vector>

using namespace handtrack;

namespace
{

bool same_mat(const cv::Mat &a, const cv::Mat &b)
{
	if (a.size() != b.size() || a.type() != b.type())
		return false;
	return a.empty() || cv::norm(a, b, cv::NORM_INF) == 0.0;
}

void expect_same(const FrameResult &a, const FrameResult &b, const std::string &where)
{
	ASSERT_EQ(a.face.has_value(), b.face.has_value()) << where;
	if (a.face) {
		EXPECT_EQ(*a.face, *b.face) << where;
	}
	EXPECT_EQ(a.clusters, b.clusters) << where;
	EXPECT_EQ(a.repaired, b.repaired) << where;
	for (int h = 0; h < 2; ++h) {
		const HandEstimate &p = a.hands[h], &q = b.hands[h];
		EXPECT_EQ(p.state, q.state) << where << " hand " << h;
		EXPECT_EQ(p.event, q.event) << where << " hand " << h;
		EXPECT_EQ(p.pixels, q.pixels) << where << " hand " << h;
		// Exact: the same moments in the same order give the same doubles.
		EXPECT_EQ(p.ellipse.cx, q.ellipse.cx) << where << " hand " << h;
		EXPECT_EQ(p.ellipse.cy, q.ellipse.cy) << where << " hand " << h;
		EXPECT_EQ(p.ellipse.alpha, q.ellipse.alpha) << where << " hand " << h;
		EXPECT_EQ(p.ellipse.theta, q.ellipse.theta) << where << " hand " << h;
	}
}

struct Pair {
	std::unique_ptr<Tracker> fast, reference;
};

Pair make_pair(Preset preset, Mode mode)
{
	Config c = preset == Preset::Default ? Config::defaults() : Config::thesis();
	c.mode = mode;
	c.kernels = Kernels::Fast;
	// Learning's SIFT and distances round differently (tests/sift_test.cpp,
	// tests/feature_database_test.cpp); every other stage must give the same bits.
	c.reference_learning = true;
	Config r = c;
	r.kernels = Kernels::Reference;
	std::string error;
	Pair p{Tracker::create(c, &error), Tracker::create(r, &error)};
	EXPECT_TRUE(p.fast && p.reference) << error;
	return p;
}

void compare_on(Pair &p, const cv::Mat &frame, const std::string &where)
{
	const FrameResult a = p.fast->process(frame);
	const FrameResult b = p.reference->process(frame);
	expect_same(a, b, where);
	const TrackerDebug &da = p.fast->debug(), &db = p.reference->debug();
	EXPECT_TRUE(same_mat(da.skin_prob, db.skin_prob)) << where << ": skin probability";
	EXPECT_TRUE(same_mat(da.skin, db.skin)) << where << ": skin mask";
	EXPECT_TRUE(same_mat(da.labels, db.labels)) << where << ": cluster labels";
}

class KernelsOnScenes : public ::testing::TestWithParam<std::tuple<std::string, Preset, Mode>>
{
};

TEST_P(KernelsOnScenes, FastKernelsGiveTheReferenceResults)
{
	const auto &[scene_name, preset, mode] = GetParam();
	Pair p = make_pair(preset, mode);
	ASSERT_TRUE(p.fast && p.reference);
	const SyntheticScene scene(scene_name);
	cv::Mat bgr;
	SceneTruth truth;
	const int frames = std::min(scene.frame_count(), 80);
	for (int i = 0; i < frames; ++i) {
		scene.render(i, bgr, truth);
		compare_on(p, bgr, scene_name + " frame " + std::to_string(i));
		if (::testing::Test::HasFailure())
			return;
	}
}

INSTANTIATE_TEST_SUITE_P(Scenes, KernelsOnScenes,
			 ::testing::Values(std::make_tuple("crossing", Preset::Default, Mode::T),
					   std::make_tuple("occlusion", Preset::Default, Mode::DT),
					   std::make_tuple("wristband", Preset::Default, Mode::DTL),
					   std::make_tuple("basic", Preset::Thesis, Mode::T),
					   std::make_tuple("distractor", Preset::Thesis,
							   Mode::DTL)));

TEST(Kernels, FastKernelsGiveTheReferenceResultsOnARealClip)
{
	const std::filesystem::path clip =
		handtrack::test::data_dir() / "eval/clips/ppl_sgb_example.mp4";
	if (!std::filesystem::exists(clip))
		GTEST_SKIP() << "no real clip at " << clip << " (set HANDTRACK_DATA)";
	for (Mode mode : {Mode::T, Mode::DTL}) {
		Pair p = make_pair(Preset::Default, mode);
		ASSERT_TRUE(p.fast && p.reference);
		cv::VideoCapture cap(clip.string());
		ASSERT_TRUE(cap.isOpened());
		cv::Mat frame;
		for (int i = 0; i < 60 && cap.read(frame); ++i) {
			compare_on(p, frame,
				   std::string(mode_name(mode)) + " frame " + std::to_string(i));
			if (::testing::Test::HasFailure())
				return;
		}
	}
}

} // namespace
