// The stationary-hand repair (ALGORITHM.md section 1, step 10) and the
// background model's update schedule (step 3), with the thesis preset.
//
// The repair is tested twice: through its pieces (HandTracker::needs_repair,
// previous_hull and the skin-in-hull rebuild, on masks drawn by hand), and
// end to end through Tracker. End to end needs a face the Viola-Jones cascade
// finds, so the frames are built on the synthetic renderer's signer; the thesis
// preset cannot track the renderer's own textured hands (its unsmoothed
// histogram leaves them speckled, and its quarter-face size filter then drops
// every fragment), so the test draws its own hands. See the comment on
// EndToEnd below for how every expected number stays exact.
#include "handtrack/association.hpp"
#include "handtrack/background_model.hpp"
#include "handtrack/clusters.hpp"
#include "handtrack/config.hpp"
#include "handtrack/hand_tracker.hpp"
#include "handtrack/synthetic_scene.hpp"
#include "handtrack/tracker.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/background_segm.hpp>

#include <cmath>

using handtrack::associate;
using handtrack::Association;
using handtrack::BackgroundConfig;
using handtrack::BackgroundModel;
using handtrack::Cluster;
using handtrack::ClusterFinder;
using handtrack::Config;
using handtrack::FrameResult;
using handtrack::HandState;
using handtrack::HandTracker;
using handtrack::index;
using handtrack::SceneTruth;
using handtrack::Side;
using handtrack::SyntheticScene;
using handtrack::Tracker;

namespace
{

// ---- the repair through its pieces ----

const cv::Size kSmall(200, 100);
const cv::Rect kRightRect(10, 80, 12, 6); // centre (15.5, 82.5)
const cv::Rect kLeftRect(170, 70, 6, 12); // centre (172.5, 75.5)

cv::Mat draw(const std::vector<cv::Rect> &rects, cv::Size size = kSmall)
{
	cv::Mat m = cv::Mat::zeros(size, CV_8U);
	for (const cv::Rect &r : rects)
		m(r).setTo(255);
	return m;
}

struct Stage {
	Config config = Config::thesis();
	HandTracker tracker{config.tracking};
	ClusterFinder finder{config.clusters, config.tracking.ellipse_scale};
	cv::Mat labels;
	std::vector<Cluster> clusters;
	Association assoc;
	std::array<std::optional<handtrack::Ellipse>, 2> predicted;

	void label_and_associate(const cv::Mat &fg_skin)
	{
		finder.find(fg_skin, 10, labels, clusters);
		predicted = tracker.predict();
		associate(labels, clusters, predicted, assoc);
	}
	void finish(FrameResult &r)
	{
		tracker.update(labels, clusters, assoc, predicted, nullptr);
		if (tracker.wants_hand()) {
			std::vector<int> candidates;
			handtrack::unclaimed_clusters(assoc, candidates);
			tracker.initialise(labels, clusters, candidates, kSmall, nullptr);
		}
		tracker.report(assoc, r);
	}
};

} // namespace

// Frame 1: both rectangles are skin and foreground; the hands start. Frame 2:
// both are still skin, but the background model has absorbed RIGHT, so the
// foreground-skin image holds LEFT only. RIGHT's predicted ellipse is empty
// (0 < 9.26, half of pi sqrt(143/12) sqrt(35/12)); LEFT's holds 20 pixels of
// its 6 x 12 rectangle (for |dx| = 0.5, |dy| <= 2.5: 12 pixels; |dx| = 1.5,
// |dy| <= 1.5: 8; |dx| = 2.5 is outside), so only RIGHT needs the repair.
// Filling RIGHT's previous hull, ANDed with skin, restores exactly its 72
// pixels, and after rebuilding RIGHT is tracked where it stood.
TEST(StationaryRepairPieces, SkinInPreviousHullRestoresStillHand)
{
	Stage s;
	FrameResult r1;
	const cv::Mat skin = draw({kRightRect, kLeftRect});
	s.label_and_associate(skin);
	s.finish(r1);
	ASSERT_EQ(r1.hand(Side::Right).state, HandState::Tracked);

	const cv::Mat foreground = draw({kLeftRect});
	cv::Mat fg_skin = skin & foreground;
	s.label_and_associate(fg_skin);
	EXPECT_EQ(s.assoc.inside[index(Side::Right)], 0);
	EXPECT_EQ(s.assoc.inside[index(Side::Left)], 20);
	ASSERT_TRUE(s.tracker.needs_repair(Side::Right, s.assoc));
	EXPECT_FALSE(s.tracker.needs_repair(Side::Left, s.assoc));

	cv::Mat repair = cv::Mat::zeros(kSmall, CV_8U);
	cv::fillConvexPoly(repair, s.tracker.previous_hull(Side::Right), cv::Scalar(255));
	repair &= skin;
	EXPECT_EQ(cv::countNonZero(repair), 72);
	EXPECT_EQ(cv::countNonZero(repair(kRightRect)), 72);
	fg_skin = skin & (foreground | repair);
	s.label_and_associate(fg_skin);
	EXPECT_EQ(s.assoc.inside[index(Side::Right)], 20); // same shape, turned a quarter
	EXPECT_FALSE(s.tracker.needs_repair(Side::Right, s.assoc));

	FrameResult r2;
	s.finish(r2);
	EXPECT_EQ(r2.hand(Side::Right).state, HandState::Tracked);
	EXPECT_EQ(r2.hand(Side::Right).pixels, 72);
	EXPECT_NEAR(r2.hand(Side::Right).ellipse.cx, 15.5, 1e-9);
	EXPECT_NEAR(r2.hand(Side::Right).ellipse.cy, 82.5, 1e-9);
	EXPECT_EQ(r2.hand(Side::Left).state, HandState::Tracked);
}

// The repair restores only skin: a hull region whose skin has gone (the hand
// really left) gives nothing back, and the hand is lost.
TEST(StationaryRepairPieces, NoSkinInHullNothingRestored)
{
	Stage s;
	FrameResult r1;
	s.label_and_associate(draw({kRightRect, kLeftRect}));
	s.finish(r1);

	const cv::Mat skin = draw({kLeftRect});
	s.label_and_associate(skin);
	ASSERT_TRUE(s.tracker.needs_repair(Side::Right, s.assoc));
	cv::Mat repair = cv::Mat::zeros(kSmall, CV_8U);
	cv::fillConvexPoly(repair, s.tracker.previous_hull(Side::Right), cv::Scalar(255));
	repair &= skin;
	EXPECT_EQ(cv::countNonZero(repair), 0);
	s.label_and_associate(skin | repair);
	FrameResult r2;
	s.finish(r2);
	EXPECT_EQ(r2.hand(Side::Right).state, HandState::Lost);
}

// ---- the repair end to end ----

namespace
{

// The signer from the renderer's "basic" scene at 320 x 240, with two
// changes that make every stage exact:
// - The face and its surroundings are turned to grey (B = G = R = luma). The
//   cascade works on the grey image, which this leaves unchanged, so it finds
//   the same face; but every sampled disc pixel now has S = 0 and H = 0, so the
//   learnt histogram is the single bin (0, 0) at 255.
// - Hands are flat grey rectangles (128, 128, 128): bin (0, 0), probability
//   255, skin. RIGHT: x 60..99, y 170..199 -> centre (79.5, 184.5); LEFT:
//   x 220..259, y 175..204 -> (239.5, 189.5); 1200 pixels each, above a quarter
//   of the ~61 x 61 face (~930), so they survive the size filter.
// Frames 0..9 show no hands (the background model learns the scene; the
// grey face is static, so never foreground). From frame 10 the hands appear
// and never move: MOG2 absorbs them within a few frames, after which only the
// repair can keep them.
struct StillHands {
	static constexpr int kAppear = 10;
	static constexpr int kFrames = 40;
	const cv::Rect right{60, 170, 40, 30};
	const cv::Rect left{220, 175, 40, 30};
	cv::Mat base;
	cv::Rect face;

	StillHands()
	{
		SyntheticScene scene("basic", cv::Size(320, 240));
		SceneTruth truth;
		scene.render(0, base, truth);
		face = truth.face;
		cv::Rect g(face.x - face.width / 4, face.y - face.height / 4, face.width * 3 / 2,
			   face.height * 3 / 2);
		g &= cv::Rect(0, 0, base.cols, base.rows);
		cv::Mat roi = base(g), grey;
		cv::cvtColor(roi, grey, cv::COLOR_BGR2GRAY);
		cv::cvtColor(grey, roi, cv::COLOR_GRAY2BGR);
	}
	cv::Mat frame(int i) const
	{
		cv::Mat f = base.clone();
		if (i >= kAppear) {
			f(right).setTo(cv::Scalar(128, 128, 128));
			f(left).setTo(cv::Scalar(128, 128, 128));
		}
		return f;
	}
};

std::unique_ptr<Tracker> make_tracker(const Config &c)
{
	std::string error;
	auto t = Tracker::create(c, &error);
	if (!t)
		ADD_FAILURE() << "Tracker::create: " << error;
	return t;
}

} // namespace

TEST(StationaryRepairEndToEnd, StillHandsKeptByRepair)
{
	const StillHands scene;
	// alpha, beta of a 40 x 30 rectangle: sqrt((1600-1)/12), sqrt((900-1)/12).
	const double alpha = std::sqrt(1599.0 / 12.0), beta = std::sqrt(899.0 / 12.0);
	const Config config = Config::thesis();
	ASSERT_TRUE(config.tracking.stationary_repair);
	auto tracker = make_tracker(config);
	ASSERT_TRUE(tracker);
	int repaired = 0, first_repair = -1;
	for (int i = 0; i < StillHands::kFrames; ++i) {
		const FrameResult r = tracker->process(scene.frame(i));
		ASSERT_TRUE(r.face_detected_this_frame)
			<< "precondition: the cascade finds the renderer's face (frame " << i
			<< ")";
		if (i < StillHands::kAppear) {
			EXPECT_EQ(r.hand(Side::Right).state, HandState::Lost) << i;
			EXPECT_EQ(r.clusters, 0) << i;
			continue;
		}
		if (r.repaired) {
			++repaired;
			if (first_repair < 0)
				first_repair = i;
		}
		for (Side s : handtrack::kSides) {
			const auto &h = r.hand(s);
			const cv::Rect &rect = s == Side::Right ? scene.right : scene.left;
			EXPECT_EQ(h.state, HandState::Tracked) << i << " " << side_name(s);
			EXPECT_NEAR(h.ellipse.cx, rect.x + 19.5, 1e-9) << i;
			EXPECT_NEAR(h.ellipse.cy, rect.y + 14.5, 1e-9) << i;
			EXPECT_NEAR(h.ellipse.alpha, alpha, 1e-9) << i;
			EXPECT_NEAR(h.ellipse.beta, beta, 1e-9) << i;
			EXPECT_NEAR(h.ellipse.theta, 0.0, 1e-9) << i;
		}
		EXPECT_EQ(r.clusters, 2) << i;
	}
	// The hands are first seen at frame 10, so no hypothesis can be starved
	// there; later MOG2 absorbs them and every frame from then on is repaired.
	EXPECT_GT(first_repair, StillHands::kAppear);
	EXPECT_EQ(repaired, StillHands::kFrames - first_repair);
	EXPECT_GT(repaired, 10);
}

// The control: with the repair off the same still hands are lost once the
// background model has absorbed them, which shows the scene really tests it.
TEST(StationaryRepairEndToEnd, StillHandsLostWithoutRepair)
{
	const StillHands scene;
	Config config = Config::thesis();
	config.tracking.stationary_repair = false;
	auto tracker = make_tracker(config);
	ASSERT_TRUE(tracker);
	FrameResult r;
	bool tracked_once = false;
	for (int i = 0; i < StillHands::kFrames; ++i) {
		r = tracker->process(scene.frame(i));
		ASSERT_TRUE(r.face_detected_this_frame) << "precondition, frame " << i;
		EXPECT_FALSE(r.repaired);
		tracked_once |= r.hand(Side::Right).state == HandState::Tracked;
	}
	EXPECT_TRUE(tracked_once);
	EXPECT_EQ(r.hand(Side::Right).state, HandState::Lost);
	EXPECT_EQ(r.hand(Side::Left).state, HandState::Lost);
	EXPECT_EQ(r.clusters, 0);
}

// ---- background model ----

namespace
{

// A plain MOG2 with the thesis' parameters, driven by the test: it learns
// (automatic rate) on the frames learn(i) says, and only classifies (rate 0)
// on the others. Shadows (127) are not foreground.
cv::Mat reference_step(cv::Ptr<cv::BackgroundSubtractorMOG2> &mog2, const cv::Mat &frame,
		       bool learn)
{
	cv::Mat raw, fg;
	mog2->apply(frame, raw, learn ? -1.0 : 0.0);
	cv::threshold(raw, fg, 200, 255, cv::THRESH_BINARY);
	return fg;
}

cv::Mat flat(cv::Scalar bgr, const cv::Rect *patch = nullptr, cv::Scalar patch_bgr = {})
{
	cv::Mat m(48, 64, CV_8UC3, bgr);
	if (patch)
		m(*patch).setTo(patch_bgr);
	return m;
}

} // namespace

TEST(BackgroundModelTest, ThesisPresetSchedule)
{
	const BackgroundConfig c = Config::thesis().background;
	EXPECT_TRUE(c.enabled);
	EXPECT_EQ(c.update_every, 2);
	EXPECT_EQ(c.history, 500);
	EXPECT_DOUBLE_EQ(c.var_threshold, 16.0);
	EXPECT_DOUBLE_EQ(c.learning_rate, -1.0);
}

// Frames alternate A (even index) and B (odd index), B being A with a red
// patch. Learning on even frames only, the model never sees B: on every odd
// frame the whole patch (20 x 10 = 200 pixels) is foreground, also at the
// end. A MOG2 driven by hand on the same schedule gives the same mask, pixel
// for pixel, every frame.
TEST(BackgroundModelTest, LearnsOnlyOnEvenFrames)
{
	const cv::Rect patch(20, 15, 20, 10);
	const cv::Mat a = flat({50, 50, 50}), b = flat({50, 50, 50}, &patch, {30, 30, 200});
	const BackgroundConfig config = Config::thesis().background;
	BackgroundModel model(config);
	auto reference = cv::createBackgroundSubtractorMOG2(config.history, config.var_threshold,
							    config.detect_shadows);
	cv::Mat fg;
	for (int i = 0; i < 60; ++i) {
		const cv::Mat &frame = i % 2 == 0 ? a : b;
		model.apply(frame, fg);
		const cv::Mat expected = reference_step(reference, frame, i % 2 == 0);
		ASSERT_EQ(cv::countNonZero(fg != expected), 0) << "frame " << i;
		if (i % 2 == 1 && i > 1) {
			EXPECT_EQ(cv::countNonZero(fg), 200) << "frame " << i;
			EXPECT_EQ(cv::countNonZero(fg(patch)), 200) << "frame " << i;
		}
	}
}

// The control for the test above: learning on every frame, B's patch joins
// the background (two modes of weight about one half each, together above
// MOG2's background ratio 0.9), so the same last frame is no longer all
// foreground. This is what an update_every of 1 would give.
TEST(BackgroundModelTest, LearningEveryFrameAbsorbsAlternation)
{
	const cv::Rect patch(20, 15, 20, 10);
	const cv::Mat a = flat({50, 50, 50}), b = flat({50, 50, 50}, &patch, {30, 30, 200});
	BackgroundConfig config = Config::thesis().background;
	config.update_every = 1;
	BackgroundModel model(config);
	auto reference = cv::createBackgroundSubtractorMOG2(config.history, config.var_threshold,
							    config.detect_shadows);
	cv::Mat fg;
	for (int i = 0; i < 60; ++i) {
		const cv::Mat &frame = i % 2 == 0 ? a : b;
		model.apply(frame, fg);
		const cv::Mat expected = reference_step(reference, frame, true);
		ASSERT_EQ(cv::countNonZero(fg != expected), 0) << "frame " << i;
	}
	EXPECT_LT(cv::countNonZero(fg), 200);
}

// The brief's form: a constant frame N times, then a changed one. With N odd
// the last constant frame is not learnt, with N even it is; either way the
// changed patch is foreground and the schedule matches the reference.
TEST(BackgroundModelTest, ConstantThenChangedMatchesReference)
{
	const cv::Rect patch(5, 5, 8, 6); // 48 pixels
	const cv::Mat still = flat({90, 120, 60});
	const cv::Mat changed = flat({90, 120, 60}, &patch, {250, 250, 250});
	for (int n : {9, 10}) {
		const BackgroundConfig config = Config::thesis().background;
		BackgroundModel model(config);
		auto reference = cv::createBackgroundSubtractorMOG2(
			config.history, config.var_threshold, config.detect_shadows);
		cv::Mat fg;
		for (int i = 0; i <= n; ++i) {
			const cv::Mat &frame = i < n ? still : changed;
			model.apply(frame, fg);
			const cv::Mat expected = reference_step(reference, frame, i % 2 == 0);
			ASSERT_EQ(cv::countNonZero(fg != expected), 0) << "n " << n << ", " << i;
		}
		EXPECT_EQ(cv::countNonZero(fg), 48) << n;
		EXPECT_EQ(cv::countNonZero(fg(patch)), 48) << n;
		// After reset() the schedule starts again at frame 0.
		model.reset();
		reference = cv::createBackgroundSubtractorMOG2(config.history, config.var_threshold,
							       config.detect_shadows);
		for (int i = 0; i < 4; ++i) {
			model.apply(still, fg);
			const cv::Mat expected = reference_step(reference, still, i % 2 == 0);
			ASSERT_EQ(cv::countNonZero(fg != expected), 0) << "after reset, " << i;
		}
	}
}

// reset() restarts the schedule: after an odd number of frames and a reset,
// the first frame learns again. Alternating A, B after the reset, B (the odd
// frames) must stay unlearnt: its 200 patch pixels foreground every time.
TEST(BackgroundModelTest, ResetRestartsSchedule)
{
	const cv::Rect patch(20, 15, 20, 10);
	const cv::Mat a = flat({50, 50, 50}), b = flat({50, 50, 50}, &patch, {30, 30, 200});
	const BackgroundConfig config = Config::thesis().background;
	BackgroundModel model(config);
	cv::Mat fg;
	for (int i = 0; i < 3; ++i)
		model.apply(a, fg);
	model.reset();
	auto reference = cv::createBackgroundSubtractorMOG2(config.history, config.var_threshold,
							    config.detect_shadows);
	for (int i = 0; i < 40; ++i) {
		const cv::Mat &frame = i % 2 == 0 ? a : b;
		model.apply(frame, fg);
		const cv::Mat expected = reference_step(reference, frame, i % 2 == 0);
		ASSERT_EQ(cv::countNonZero(fg != expected), 0) << "frame " << i;
		if (i % 2 == 1) {
			EXPECT_EQ(cv::countNonZero(fg(patch)), 200) << "frame " << i;
		}
	}
}

// At downscale 2 the model sees 2x2 blocks. After 40 frames of grey 60, a white 8x8 square
// on even coordinates covers exactly 4x4 blocks: the mask is that square, no more. Moved by
// one pixel, the square touches 5x5 blocks (the edge ones a quarter or half white, still
// some 49 levels or more off the grey, far beyond MOG2's threshold of 4 standard deviations
// of its minimum variance): the mask is those blocks, 10x10 pixels from (16, 16).
TEST(BackgroundModelTest, DownscaleTwoClassifiesTwoByTwoBlocks)
{
	BackgroundConfig config = Config::defaults().background;
	config.downscale = 2;
	for (const int at : {16, 17}) {
		BackgroundModel model(config);
		cv::Mat fg;
		for (int i = 0; i < 40; ++i)
			model.apply(flat({60, 60, 60}), fg);
		ASSERT_EQ(cv::countNonZero(fg), 0);
		const cv::Rect square(at, at, 8, 8);
		model.apply(flat({60, 60, 60}, &square, {255, 255, 255}), fg);
		ASSERT_EQ(fg.size(), cv::Size(64, 48));
		ASSERT_EQ(fg.type(), CV_8U);
		const cv::Rect expected = at == 16 ? square : cv::Rect(16, 16, 10, 10);
		EXPECT_EQ(cv::countNonZero(fg), expected.area()) << "square at " << at;
		EXPECT_EQ(cv::countNonZero(fg(expected)), expected.area()) << "square at " << at;
	}
}

TEST(BackgroundModelTest, DisabledMeansAllForeground)
{
	BackgroundConfig config = Config::thesis().background;
	config.enabled = false;
	BackgroundModel model(config);
	cv::Mat fg;
	model.apply(flat({1, 2, 3}), fg);
	ASSERT_EQ(fg.type(), CV_8U);
	EXPECT_EQ(cv::countNonZero(fg), 48 * 64);
}
