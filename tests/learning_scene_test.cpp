// The learning phase (DTL) through the whole pipeline on the "wristband"
// scene: a right hand with a textured wristband, a skin-coloured ball beside
// which it stops, out of the frame and back on the ball's far side. Scored
// against the renderer's exact truth, and against DT on the same frames to
// show what learning adds.
#include "handtrack/clip_runner.hpp"
#include "handtrack/config.hpp"
#include "handtrack/hand_features.hpp"
#include "handtrack/hand_learner.hpp"
#include "handtrack/synthetic_scene.hpp"
#include "handtrack/tracker.hpp"
#include "handtrack/types.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <array>
#include <cmath>
#include <filesystem>
#include <map>
#include <sstream>

using handtrack::ClipRun;
using handtrack::Config;
using handtrack::HandEvent;
using handtrack::Mode;
using handtrack::Side;

namespace
{

constexpr const char *kCascade =
	"/usr/share/opencv4/haarcascades/haarcascade_frontalface_default.xml";
constexpr double kRadiusPx = 10.0;
constexpr double kHeight = 480.0;   // the scene's frame
constexpr double kHandReach = 45.0; // from a hand's centroid to its fingertips, about

const ClipRun &run_in(Mode mode)
{
	static std::map<Mode, ClipRun> runs;
	auto found = runs.find(mode);
	if (found != runs.end())
		return found->second;
	Config config = Config::defaults();
	config.mode = mode;
	ClipRun &run = runs[mode];
	std::string error;
	if (!handtrack::run_source(config, "synthetic:wristband", run, &error))
		ADD_FAILURE() << error;
	return run;
}

double error_px(const ClipRun &run, size_t f, Side s)
{
	const auto &e = run.positions[f][index(s)];
	const cv::Point2d t =
		s == Side::Right ? run.truth[f].right.centre : run.truth[f].left.centre;
	return e ? std::hypot(e->x - t.x, e->y - t.y) : 1e9;
}

// The frames after the right hand's absence: from its first visible frame on.
size_t return_frame(const ClipRun &run)
{
	bool gone = false;
	for (size_t f = 0; f < run.truth.size(); ++f) {
		gone |= !run.truth[f].right.visible;
		if (gone && run.truth[f].right.visible)
			return f;
	}
	return run.truth.size();
}

// The skin components of a rendered frame (the YCrCb skin rule, no motion),
// as clusters with exact boxes; labels in labels.
std::vector<handtrack::Cluster> skin_clusters(const cv::Mat &bgr, cv::Mat &labels)
{
	cv::Mat skin, stats, centroids;
	handtrack::skin_rule_mask(bgr, skin);
	const int n = cv::connectedComponentsWithStats(skin, labels, stats, centroids, 8, CV_32S);
	std::vector<handtrack::Cluster> out;
	for (int l = 1; l < n; ++l) {
		handtrack::Cluster c;
		c.label = l;
		c.area = stats.at<int>(l, cv::CC_STAT_AREA);
		c.box = cv::Rect(
			stats.at<int>(l, cv::CC_STAT_LEFT), stats.at<int>(l, cv::CC_STAT_TOP),
			stats.at<int>(l, cv::CC_STAT_WIDTH), stats.at<int>(l, cv::CC_STAT_HEIGHT));
		out.push_back(c);
	}
	return out;
}

// The cluster holding point p, or -1.
int cluster_at(const std::vector<handtrack::Cluster> &cs, const cv::Mat &labels, cv::Point p)
{
	const int l = labels.at<int>(p);
	for (size_t i = 0; i < cs.size(); ++i)
		if (cs[i].label == l && l > 0)
			return int(i);
	return -1;
}

// Both hands of two results of frame f, to the bit.
void expect_same_hands(const handtrack::FrameResult &a, const handtrack::FrameResult &b, size_t f)
{
	for (Side s : handtrack::kSides) {
		const auto &x = a.hand(s), &y = b.hand(s);
		EXPECT_EQ(x.state, y.state) << f;
		EXPECT_EQ(x.event, y.event) << f;
		EXPECT_EQ(x.ellipse.cx, y.ellipse.cx) << f;
		EXPECT_EQ(x.ellipse.cy, y.ellipse.cy) << f;
		EXPECT_EQ(x.ellipse.alpha, y.ellipse.alpha) << f;
		EXPECT_EQ(x.confidence, y.confidence) << f;
	}
}

class LearningScene : public testing::Test
{
protected:
	void SetUp() override
	{
		if (!std::filesystem::exists(kCascade))
			GTEST_SKIP()
				<< "OpenCV's frontal face cascade is not installed at " << kCascade;
		dtl_ = &run_in(Mode::DTL);
		ASSERT_EQ(dtl_->positions.size(), 200u);
		ASSERT_EQ(dtl_->truth.size(), 200u);
	}
	const ClipRun *dtl_ = nullptr;
};

} // namespace

TEST_F(LearningScene, TheRightHandComesBackAsRightOnTheFarSideOfTheBall)
{
	const ClipRun &run = *dtl_;
	const size_t back = return_frame(run);
	ASSERT_LT(back, run.truth.size()) << "the right hand never left and came back";
	// Re-acquired by its features, as RIGHT, soon after it is back in view.
	size_t found = 0;
	for (size_t f = back; f < run.results.size() && !found; ++f)
		if (run.results[f].hand(Side::Right).event == HandEvent::Reacquired)
			found = f;
	ASSERT_GT(found, 0u) << "the right hand was never re-acquired after frame " << back;
	EXPECT_LE(found, back + 15);
	// From then on the right estimate is on the right hand, and the left on the
	// left, but for the frames where the right hand still comes in through the
	// bottom edge: part of it is outside the frame, and the truth (the centroid
	// of the whole hand) is where no estimate from the image can be.
	std::ostringstream misses;
	int missed = 0, checked = 0;
	for (size_t f = found; f < run.results.size(); ++f)
		for (Side s : handtrack::kSides) {
			if (s == Side::Right && run.truth[f].right.centre.y > kHeight - kHandReach)
				continue;
			++checked;
			if (error_px(run, f, s) > kRadiusPx) {
				++missed;
				misses << " " << f << handtrack::side_name(s)[0] << "("
				       << error_px(run, f, s) << ")";
			}
		}
	EXPECT_GT(checked, 100);
	EXPECT_EQ(missed, 0) << "frames beyond " << kRadiusPx << " px:" << misses.str();
}

TEST_F(LearningScene, WithoutLearningTheRightHandIsNotFoundAgain)
{
	// The same frames in DT: the start rule gives RIGHT only to clusters on the
	// image-left of the face, so the returning hand is not taken as RIGHT. This
	// is what the test above depends on the learning phase for.
	const ClipRun &dt = run_in(Mode::DT);
	const size_t back = return_frame(dt);
	int right_on_hand = 0, frames = 0;
	for (size_t f = back + 15; f < dt.results.size(); ++f, ++frames)
		right_on_hand += error_px(dt, f, Side::Right) <= kRadiusPx;
	EXPECT_LT(right_on_hand, frames / 2) << right_on_hand << " of " << frames;
}

TEST_F(LearningScene, TheHandStopsBesideTheBallAndStaysOnTheHand)
{
	// While the hand rests beside the ball (skin both, a few pixels apart), the
	// right estimate never moves onto the ball.
	const ClipRun &run = *dtl_;
	for (size_t f = 60; f < 80; ++f) {
		if (!run.truth[f].right.visible)
			continue;
		EXPECT_LE(error_px(run, f, Side::Right), kRadiusPx) << "frame " << f;
	}
}

// The daemon publishes a frame's report before its learning (Tracker::
// process_deferring_learning, then finish_learning): the same tracks as process() on every
// frame of the scene, whether the caller finishes the learning itself or leaves it to the
// next frame, with learning left over on most learning frames and done at once on those
// where a hand comes back.
TEST_F(LearningScene, LearningAfterTheReportGivesTheSameTracks)
{
	Config config = Config::defaults();
	config.mode = Mode::DTL;
	std::string error;
	const std::unique_ptr<handtrack::Tracker> plain = handtrack::Tracker::create(config,
										     &error),
						  late = handtrack::Tracker::create(config, &error);
	ASSERT_TRUE(plain && late) << error;
	const handtrack::SyntheticScene scene("wristband");
	// Two frames in turn: learning left to the next call still reads its own frame.
	cv::Mat frames[2];
	handtrack::SceneTruth truth;
	int reacquired = 0, gone_frames = 0;
	std::array<int, 2> lost_run{0, 0};
	for (int f = 0; f < scene.frame_count(); ++f) {
		cv::Mat &bgr = frames[f % 2];
		scene.render(f, bgr, truth);
		const handtrack::FrameResult a = plain->process(bgr);
		const handtrack::FrameResult b = late->process_deferring_learning(bgr);
		// While a hand is gone (reported lost for lost_after_frames in a row, so no
		// longer a hypothesis), the frame may start or re-acquire it, reading the
		// databases: its learning is done first. So it is on a re-acquisition.
		for (Side s : handtrack::kSides) {
			int &run = lost_run[size_t(index(s))];
			run = b.hand(s).state == handtrack::HandState::Lost ? run + 1 : 0;
			if (run >= config.tracking.lost_after_frames ||
			    b.hand(s).event == HandEvent::Reacquired) {
				EXPECT_FALSE(late->learning_pending()) << f;
				gone_frames += f % 3 == 0;
			}
		}
		// Only learning frames (learn_every = 3) leave learning to do.
		if (f % 3 != 0) {
			EXPECT_FALSE(late->learning_pending()) << f;
		}
		// Learning frames are every third: this leaves every other one to the next call.
		if (f % 2 == 0)
			late->finish_learning();
		expect_same_hands(a, b, size_t(f));
		if (HasFailure())
			return; // the first frame that differs is the one to look at
		for (Side s : handtrack::kSides)
			reacquired += a.hand(s).event == HandEvent::Reacquired;
	}
	late->finish_learning();
	EXPECT_EQ(late->stats().sift_runs, plain->stats().sift_runs);
	EXPECT_EQ(plain->stats().deferred_learning, 0);
	// learn_every = 3: 67 of the 200 frames learn, nearly all after the report.
	EXPECT_GT(late->stats().deferred_learning, 40);
	EXPECT_LE(late->stats().deferred_learning, 67);
	EXPECT_GT(reacquired, 0);
	EXPECT_GT(gone_frames, 5); // learning frames with a hand gone: learnt in place
}

TEST_F(LearningScene, TheSameInputGivesTheSameOutput)
{
	Config config = Config::defaults();
	config.mode = Mode::DTL;
	ClipRun again;
	std::string error;
	ASSERT_TRUE(handtrack::run_source(config, "synthetic:wristband", again, &error)) << error;
	const ClipRun &first = *dtl_;
	ASSERT_EQ(again.results.size(), first.results.size());
	for (size_t f = 0; f < first.results.size(); ++f)
		expect_same_hands(first.results[f], again.results[f], f);
}

TEST(LearningStageOnTheScene, VotingPicksTheHandOverTheBallItTouches)
{
	// The learning stage alone on the scene's frames: the right hand's features
	// are learnt while it loops on its own (frames 20-59), then, while it rests
	// beside the ball (frames 67-80: skin both, 6 px apart), the hand's features
	// vote between the two. The hand must win every frame, and the ball must get
	// no more than a fifth of its votes: the wristband, not the skin, decides.
	const handtrack::SyntheticScene scene("wristband");
	handtrack::LearningConfig config = Config::defaults().learning;
	handtrack::HandLearner learner(config);
	cv::Mat bgr, grey, labels;
	handtrack::SceneTruth truth;
	for (int f = 20; f < 60; ++f) {
		scene.render(f, bgr, truth);
		cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
		const auto cs = skin_clusters(bgr, labels);
		const int hand = cluster_at(cs, labels, cv::Point(truth.right.centre));
		ASSERT_GE(hand, 0) << "frame " << f;
		learner.set_frame(grey, nullptr, 1.0, f);
		learner.learn(Side::Right, labels, cs[size_t(hand)]);
	}
	ASSERT_GT(learner.database(Side::Right).size(), 50);
	const cv::Point ball(150, 400); // the scene's ball, at 640x480
	for (int f = 67; f <= 80; ++f) {
		scene.render(f, bgr, truth);
		cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
		const auto cs = skin_clusters(bgr, labels);
		const int hand = cluster_at(cs, labels, cv::Point(truth.right.centre));
		const int other = cluster_at(cs, labels, ball);
		ASSERT_GE(hand, 0) << "frame " << f;
		ASSERT_GE(other, 0) << "frame " << f;
		ASSERT_NE(hand, other)
			<< "frame " << f << ": the hand and the ball are one component";
		learner.set_frame(grey, nullptr, 1.0, f);
		std::vector<int> votes;
		learner.vote(Side::Right, labels, cs, {other, hand}, votes);
		EXPECT_GT(votes[1], votes[0]) << "frame " << f;
		EXPECT_LE(5 * votes[0], votes[1])
			<< "frame " << f << ": hand " << votes[1] << ", ball " << votes[0];
	}
}
