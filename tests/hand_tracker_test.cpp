// The two hypotheses over time (ALGORITHM.md section 1, steps 6, 7 and 10)
// with the thesis preset: the bottom-corner initial rule, the constant-
// velocity prediction C(t) = 2 C(t-1) - C(t-2), and the stationary-hand test.
//
// Hands are axis-aligned rectangles of whole pixels. A 12 x 6 rectangle has
// variances (144 - 1)/12 and (36 - 1)/12, so its ellipse has
// alpha = sqrt(143/12), beta = sqrt(35/12), theta = 0; a 6 x 12 one the same
// axes with theta = pi/2. Centres are the mean of the pixel coordinates:
// x0 + (w - 1)/2, y0 + (h - 1)/2.
#include "handtrack/association.hpp"
#include "handtrack/clusters.hpp"
#include "handtrack/config.hpp"
#include "handtrack/hand_tracker.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>

using handtrack::associate;
using handtrack::Association;
using handtrack::Cluster;
using handtrack::ClusterFinder;
using handtrack::Config;
using handtrack::Ellipse;
using handtrack::FrameResult;
using handtrack::HandState;
using handtrack::HandTracker;
using handtrack::index;
using handtrack::Side;

namespace
{

const double kMajor = std::sqrt(143.0 / 12.0);
const double kMinor = std::sqrt(35.0 / 12.0);
const cv::Size kFrame(200, 100);

// One frame of the thesis' tracking loop on a binary foreground-skin mask:
// label, associate against the prediction, update, start hands from the
// clusters no hypothesis holds. Kept in one place so that the stage API can
// change without touching the tests.
struct Harness {
	Config config = Config::thesis();
	HandTracker tracker{config.tracking};
	ClusterFinder finder{config.clusters, config.tracking.ellipse_scale};
	cv::Mat labels;
	std::vector<Cluster> clusters;
	Association assoc;
	FrameResult result;

	void step(const std::vector<cv::Rect> &rects)
	{
		cv::Mat mask = cv::Mat::zeros(kFrame, CV_8U);
		for (const cv::Rect &r : rects)
			mask(r).setTo(255);
		finder.find(mask, 10, labels, clusters);
		const auto predicted = tracker.predict();
		associate(labels, clusters, predicted, assoc);
		tracker.update(labels, clusters, assoc, predicted, nullptr);
		if (tracker.wants_hand()) {
			std::vector<int> candidates;
			handtrack::unclaimed_clusters(assoc, candidates);
			tracker.initialise(labels, clusters, candidates, kFrame, nullptr);
		}
		result = FrameResult{};
		tracker.report(assoc, result);
	}
};

Cluster cluster_at(double cx, double cy)
{
	Cluster c;
	c.ellipse.cx = cx;
	c.ellipse.cy = cy;
	return c;
}

std::set<std::pair<int, int>> as_set(const std::vector<cv::Point> &pts)
{
	std::set<std::pair<int, int>> s;
	for (const cv::Point &p : pts)
		s.insert({p.x, p.y});
	return s;
}

std::set<std::pair<int, int>> corners(const cv::Rect &r)
{
	const int x1 = r.x + r.width - 1, y1 = r.y + r.height - 1;
	return {{r.x, r.y}, {x1, r.y}, {x1, y1}, {r.x, y1}};
}

} // namespace

// Bottom-left corner (0, 480), bottom-right (640, 480). Clusters at
// (100, 400), (540, 420), (320, 100): distances to bottom-left 128.1, 543.3,
// 496.8, so RIGHT = 0; to bottom-right 546.0, 116.6, 496.8, so LEFT = 1.
TEST(InitialAssignment, BottomLeftIsRightBottomRightIsLeft)
{
	const std::vector<Cluster> cs{cluster_at(100, 400), cluster_at(540, 420),
				      cluster_at(320, 100)};
	const auto pick =
		HandTracker::initial_assignment(cs, {0, 1, 2}, {true, true}, cv::Size(640, 480));
	EXPECT_EQ(pick[index(Side::Right)], 0);
	EXPECT_EQ(pick[index(Side::Left)], 1);
	// Listed in the other order, the answer follows the positions.
	const std::vector<Cluster> swapped{cs[1], cs[2], cs[0]};
	const auto pick2 = HandTracker::initial_assignment(swapped, {0, 1, 2}, {true, true},
							   cv::Size(640, 480));
	EXPECT_EQ(pick2[index(Side::Right)], 2);
	EXPECT_EQ(pick2[index(Side::Left)], 0);
}

// Both corners want cluster 0 at (330, 470): 330.2 from bottom-left, 310.2
// from bottom-right, so LEFT keeps it and RIGHT takes its next best, 1.
TEST(InitialAssignment, SharedFavouriteGoesToNearerCorner)
{
	const std::vector<Cluster> cs{cluster_at(330, 470), cluster_at(320, 100)};
	const auto pick =
		HandTracker::initial_assignment(cs, {0, 1}, {true, true}, cv::Size(640, 480));
	EXPECT_EQ(pick[index(Side::Left)], 0);
	EXPECT_EQ(pick[index(Side::Right)], 1);
	// A single cluster on the left half goes to RIGHT, and LEFT gets none.
	const std::vector<Cluster> one{cluster_at(100, 400)};
	const auto pick1 =
		HandTracker::initial_assignment(one, {0}, {true, true}, cv::Size(640, 480));
	EXPECT_EQ(pick1[index(Side::Right)], 0);
	EXPECT_EQ(pick1[index(Side::Left)], -1);
}

TEST(InitialAssignment, OnlyWantedHandsAndCandidates)
{
	const std::vector<Cluster> cs{cluster_at(100, 400), cluster_at(540, 420)};
	auto pick = HandTracker::initial_assignment(cs, {0, 1}, {false, true}, cv::Size(640, 480));
	EXPECT_EQ(pick[index(Side::Right)], -1);
	EXPECT_EQ(pick[index(Side::Left)], 1);
	// Cluster 0 is not a candidate: RIGHT must take 1, the only one left.
	pick = HandTracker::initial_assignment(cs, {1}, {true, false}, cv::Size(640, 480));
	EXPECT_EQ(pick[index(Side::Right)], 1);
	EXPECT_EQ(pick[index(Side::Left)], -1);
	pick = HandTracker::initial_assignment(cs, {}, {true, true}, cv::Size(640, 480));
	EXPECT_EQ(pick[0], -1);
	EXPECT_EQ(pick[1], -1);
}

// The first frame starts both hands through the tracker itself: the
// rectangle at the image's bottom-left becomes RIGHT.
TEST(HandTrackerTest, StartsByBottomCorners)
{
	Harness h;
	EXPECT_TRUE(h.tracker.wants_hand());
	const auto none = h.tracker.predict();
	EXPECT_FALSE(none[0]);
	EXPECT_FALSE(none[1]);

	// LEFT: x 170..175, y 70..81 -> (172.5, 75.5). RIGHT: x 10..21, y 80..85 ->
	// (15.5, 82.5). The left one listed first, to show order does not matter.
	h.step({cv::Rect(170, 70, 6, 12), cv::Rect(10, 80, 12, 6)});
	EXPECT_FALSE(h.tracker.wants_hand());
	const auto p = h.tracker.predict();
	ASSERT_TRUE(p[index(Side::Right)]);
	ASSERT_TRUE(p[index(Side::Left)]);
	EXPECT_NEAR(p[index(Side::Right)]->cx, 15.5, 1e-9);
	EXPECT_NEAR(p[index(Side::Right)]->cy, 82.5, 1e-9);
	EXPECT_NEAR(p[index(Side::Left)]->cx, 172.5, 1e-9);
	EXPECT_NEAR(p[index(Side::Left)]->cy, 75.5, 1e-9);
	EXPECT_TRUE(h.result.hand(Side::Right).has_position);
	EXPECT_EQ(h.result.hand(Side::Right).state, HandState::Tracked);
	EXPECT_NEAR(h.result.hand(Side::Right).ellipse.cx, 15.5, 1e-9);
	EXPECT_NEAR(h.result.hand(Side::Left).ellipse.cx, 172.5, 1e-9);
}

// Frame 1: RIGHT at (15.5, 82.5), LEFT at (172.5, 75.5). Frame 2: RIGHT moved
// by (+2, -1) to x 12..23, y 79..84 -> (17.5, 81.5); LEFT by (-1, +2) to
// x 169..174, y 72..83 -> (171.5, 77.5). Prediction for frame 3:
// RIGHT 2 (17.5, 81.5) - (15.5, 82.5) = (19.5, 80.5),
// LEFT 2 (171.5, 77.5) - (172.5, 75.5) = (170.5, 79.5); axes and angles those
// of the frame-2 ellipses.
TEST(HandTrackerTest, ConstantVelocityPrediction)
{
	Harness h;
	h.step({cv::Rect(10, 80, 12, 6), cv::Rect(170, 70, 6, 12)});
	// One centre known: the prediction is the ellipse itself.
	auto p = h.tracker.predict();
	ASSERT_TRUE(p[0] && p[1]);
	EXPECT_NEAR(p[0]->cx, 15.5, 1e-9);
	EXPECT_NEAR(p[0]->cy, 82.5, 1e-9);

	h.step({cv::Rect(12, 79, 12, 6), cv::Rect(169, 72, 6, 12)});
	ASSERT_GE(h.assoc.cluster[0], 0);
	p = h.tracker.predict();
	ASSERT_TRUE(p[0] && p[1]);
	const Ellipse &r = *p[index(Side::Right)], &l = *p[index(Side::Left)];
	EXPECT_NEAR(r.cx, 19.5, 1e-9);
	EXPECT_NEAR(r.cy, 80.5, 1e-9);
	EXPECT_NEAR(r.alpha, kMajor, 1e-9);
	EXPECT_NEAR(r.beta, kMinor, 1e-9);
	EXPECT_NEAR(r.theta, 0.0, 1e-9);
	EXPECT_NEAR(l.cx, 170.5, 1e-9);
	EXPECT_NEAR(l.cy, 79.5, 1e-9);
	EXPECT_NEAR(l.alpha, kMajor, 1e-9);
	EXPECT_NEAR(l.beta, kMinor, 1e-9);
	EXPECT_NEAR(l.theta, M_PI / 2, 1e-9);
	// The reported estimate is the measured one, not the prediction.
	EXPECT_NEAR(h.result.hand(Side::Right).ellipse.cx, 17.5, 1e-9);
	EXPECT_NEAR(h.result.hand(Side::Right).ellipse.cy, 81.5, 1e-9);

	// Frame 3 exactly where predicted: x 14..25, y 78..83. The next
	// prediction continues the line: 2 (19.5, 80.5) - (17.5, 81.5) = (21.5, 79.5).
	h.step({cv::Rect(14, 78, 12, 6), cv::Rect(168, 74, 6, 12)});
	p = h.tracker.predict();
	ASSERT_TRUE(p[0] && p[1]);
	EXPECT_NEAR(p[0]->cx, 21.5, 1e-9);
	EXPECT_NEAR(p[0]->cy, 79.5, 1e-9);
	// LEFT: frame 3 at x 168..173, y 74..85 -> (170.5, 79.5); next 2 (170.5, 79.5)
	// - (171.5, 77.5) = (169.5, 81.5).
	EXPECT_NEAR(p[1]->cx, 169.5, 1e-9);
	EXPECT_NEAR(p[1]->cy, 81.5, 1e-9);
}

// A hand whose predicted ellipse is empty this frame is lost at once
// (lost_after_frames = 1) and keeps its last position for the report.
TEST(HandTrackerTest, LostWithoutSupport)
{
	Harness h;
	h.step({cv::Rect(10, 80, 12, 6), cv::Rect(170, 70, 6, 12)});
	h.step({cv::Rect(170, 70, 6, 12)});
	EXPECT_EQ(h.result.hand(Side::Right).state, HandState::Lost);
	EXPECT_TRUE(h.result.hand(Side::Right).has_position);
	EXPECT_NEAR(h.result.hand(Side::Right).ellipse.cx, 15.5, 1e-9);
	EXPECT_EQ(h.result.hand(Side::Left).state, HandState::Tracked);
	EXPECT_TRUE(h.tracker.previous_hull(Side::Right).empty());
	EXPECT_FALSE(h.tracker.predict()[index(Side::Right)]);
}

// One cluster covering both predicted ellipses: both hands take it.
TEST(HandTrackerTest, SharedClusterIsOccluded)
{
	Harness h;
	h.step({cv::Rect(10, 80, 12, 6), cv::Rect(170, 70, 6, 12)});
	h.step({cv::Rect(10, 72, 170, 14)});
	EXPECT_EQ(h.assoc.cluster[0], 0);
	EXPECT_EQ(h.assoc.cluster[1], 0);
	EXPECT_EQ(h.result.hand(Side::Right).state, HandState::Occluded);
	EXPECT_EQ(h.result.hand(Side::Left).state, HandState::Occluded);
}

// The hull kept for the repair is the previous cluster's: the four corner
// pixels of the rectangle.
TEST(HandTrackerTest, PreviousHullIsLastClusterHull)
{
	Harness h;
	EXPECT_TRUE(h.tracker.previous_hull(Side::Right).empty());
	const cv::Rect r1(10, 80, 12, 6), l1(170, 70, 6, 12);
	h.step({r1, l1});
	EXPECT_EQ(as_set(h.tracker.previous_hull(Side::Right)), corners(r1));
	EXPECT_EQ(as_set(h.tracker.previous_hull(Side::Left)), corners(l1));
	const cv::Rect r2(12, 79, 12, 6);
	h.step({r2, l1});
	EXPECT_EQ(as_set(h.tracker.previous_hull(Side::Right)), corners(r2));
}

// pi alpha beta = pi sqrt(143 x 35)/12 = pi sqrt(5005)/12 = 18.52; half of it
// is 9.26, so 9 pixels inside call for the repair and 10 do not.
TEST(HandTrackerTest, NeedsRepairBelowHalfTheEllipseArea)
{
	Harness h;
	Association a;
	EXPECT_FALSE(h.tracker.needs_repair(Side::Right, a)); // no hand yet
	h.step({cv::Rect(10, 80, 12, 6), cv::Rect(170, 70, 6, 12)});
	a.inside = {9, 10};
	EXPECT_TRUE(h.tracker.needs_repair(Side::Right, a));
	EXPECT_FALSE(h.tracker.needs_repair(Side::Left, a));
	a.inside = {10, 9};
	EXPECT_FALSE(h.tracker.needs_repair(Side::Right, a));
	EXPECT_TRUE(h.tracker.needs_repair(Side::Left, a));
	a.inside = {0, 72};
	EXPECT_TRUE(h.tracker.needs_repair(Side::Right, a));
	EXPECT_FALSE(h.tracker.needs_repair(Side::Left, a));
}

TEST(HandTrackerTest, NoRepairWhenDisabled)
{
	Harness h;
	h.config.tracking.stationary_repair = false;
	h.tracker = HandTracker(h.config.tracking);
	h.step({cv::Rect(10, 80, 12, 6), cv::Rect(170, 70, 6, 12)});
	Association a;
	a.inside = {0, 0};
	EXPECT_FALSE(h.tracker.needs_repair(Side::Right, a));
	EXPECT_FALSE(h.tracker.needs_repair(Side::Left, a));
}

TEST(HandTrackerTest, ResetForgetsHands)
{
	Harness h;
	h.step({cv::Rect(10, 80, 12, 6), cv::Rect(170, 70, 6, 12)});
	h.tracker.reset();
	EXPECT_TRUE(h.tracker.wants_hand());
	EXPECT_FALSE(h.tracker.predict()[0]);
	EXPECT_TRUE(h.tracker.previous_hull(Side::Right).empty());
}
