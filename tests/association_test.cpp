// The association rules of ALGORITHM.md section 1, step 9, on clusters drawn
// by hand. Hypotheses are circles (alpha = beta = r, theta = 0) wherever the
// rule allows, so that "inside" is dx^2 + dy^2 < r^2 and "nearest" is plain
// Euclidean distance scaled by 1/r; every count below is worked out from that.
#include "handtrack/association.hpp"
#include "handtrack/clusters.hpp"
#include "handtrack/config.hpp"

#include <gtest/gtest.h>

#include <optional>

using handtrack::associate;
using handtrack::Association;
using handtrack::Cluster;
using handtrack::ClusterFinder;
using handtrack::Config;
using handtrack::Ellipse;

namespace
{

struct Scene {
	cv::Mat labels;
	std::vector<Cluster> clusters;
	int index_of(const cv::Rect &box) const
	{
		for (size_t i = 0; i < clusters.size(); ++i)
			if (clusters[i].box == box)
				return int(i);
		return -1;
	}
};

Scene make_scene(const std::vector<cv::Rect> &rects, cv::Size size = {100, 40})
{
	cv::Mat mask = cv::Mat::zeros(size, CV_8U);
	for (const cv::Rect &r : rects)
		mask(r).setTo(255);
	Scene s;
	ClusterFinder(Config::thesis().clusters, 1.0).find(mask, 10, s.labels, s.clusters);
	return s;
}

Ellipse circle(double cx, double cy, double r)
{
	return Ellipse{cx, cy, r, r, 0.0};
}

using Hyps = std::array<std::optional<Ellipse>, 2>;

// A circle of radius 1.5 around an integer pixel holds the 3 x 3 block:
// dx^2 + dy^2 <= 2 < 2.25, while (2, 0) gives 4.
constexpr double kBlock = 1.5;

// The 20 x 10 rectangle x 10..29, y 10..19: 200 pixels.
const cv::Rect kWide(10, 10, 20, 10);

} // namespace

// Rule 1 and rule 2 on one cluster. R sits at (12, 15), L at (27, 15), both
// radius 1.5: 9 pixels inside each. The other 182 go to the nearer centre;
// the midpoint is x = 19.5, so columns 10..19 (100 pixels) are R's and
// columns 20..29 (100) L's, inside pixels included.
TEST(AssociationTest, InsidePixelsAndNearestSplit)
{
	const Scene s = make_scene({kWide});
	ASSERT_EQ(s.clusters.size(), 1u);
	Association out;
	associate(s.labels, s.clusters, Hyps{circle(12, 15, kBlock), circle(27, 15, kBlock)}, out);
	EXPECT_EQ(out.inside[0], 9);
	EXPECT_EQ(out.inside[1], 9);
	ASSERT_EQ(out.supported.size(), 1u);
	EXPECT_TRUE(out.supported[0]);
	EXPECT_EQ(out.shared[0][0], 100);
	EXPECT_EQ(out.shared[1][0], 100);
	EXPECT_EQ(out.cluster[0], 0);
	EXPECT_EQ(out.cluster[1], 0);
	EXPECT_DOUBLE_EQ(out.assigned[0].n, 100.0);
	EXPECT_DOUBLE_EQ(out.assigned[1].n, 100.0);
	// R's pixels are columns 10..19 x 10 rows: sum x = 10 x 145 = 1450.
	EXPECT_DOUBLE_EQ(out.assigned[0].sx, 1450.0);
	// L's: columns 20..29: 10 x 245 = 2450.
	EXPECT_DOUBLE_EQ(out.assigned[1].sx, 2450.0);
}

// Rule 1, inside both: R at (15, 15), L at (16, 15), radius 1.5. R holds
// x 14..16, L x 15..17 (y 14..16 for both), so the 6 pixels x 15..16 are
// inside both and count for both. Outside both (200 - 12 = 188 pixels) the
// midpoint is x = 15.5: R takes columns 10..15 (60) minus its 6 union pixels
// there = 54, L columns 16..29 (140) minus 6 = 134.
// R = 9 + 54 = 63, L = 9 + 134 = 143; 63 + 143 = 200 + 6 shared.
TEST(AssociationTest, PixelsInsideBothEllipsesGoToBoth)
{
	const Scene s = make_scene({kWide});
	Association out;
	associate(s.labels, s.clusters, Hyps{circle(15, 15, kBlock), circle(16, 15, kBlock)}, out);
	EXPECT_EQ(out.inside[0], 9);
	EXPECT_EQ(out.inside[1], 9);
	EXPECT_EQ(out.shared[0][0], 63);
	EXPECT_EQ(out.shared[1][0], 143);
	EXPECT_EQ(out.cluster[0], 0);
	EXPECT_EQ(out.cluster[1], 0);
	EXPECT_DOUBLE_EQ(out.assigned[0].n, 63.0);
	EXPECT_DOUBLE_EQ(out.assigned[1].n, 143.0);
	// R: columns 10..15 in full (10 x 75 = 750) plus its inside pixels at
	// x = 16 (3 x 16 = 48): 798.
	EXPECT_DOUBLE_EQ(out.assigned[0].sx, 798.0);
}

// Rule 2 is by D, not by Euclidean distance. One row of 20 pixels,
// x 8..27, y 15. R: circle at (0, 15), radius 10 (pixels x 8, 9 inside:
// D = 0.8, 0.9). L: circle at (31, 15), radius 2 (no pixel inside). Outside
// pixels: D_R = x/10, D_L = (31 - x)/2, D_R < D_L for x < 310/12 = 25.8, so R
// takes x 10..25 (16) and L x 26, 27 (2); Euclidean distance would have
// split at x = 15.5 instead.
TEST(AssociationTest, NearestIsByEllipseDistance)
{
	const Scene s = make_scene({cv::Rect(8, 15, 20, 1)});
	ASSERT_EQ(s.clusters.size(), 1u);
	Association out;
	associate(s.labels, s.clusters, Hyps{circle(0, 15, 10), circle(31, 15, 2)}, out);
	EXPECT_EQ(out.inside[0], 2);
	EXPECT_EQ(out.inside[1], 0);
	EXPECT_TRUE(out.supported[0]);
	EXPECT_EQ(out.shared[0][0], 18);
	EXPECT_EQ(out.shared[1][0], 2);
	EXPECT_DOUBLE_EQ(out.assigned[1].n, 2.0);
	EXPECT_DOUBLE_EQ(out.assigned[1].sx, 53.0); // 26 + 27
	// L holds no pixel of its own but still takes the cluster by rule 2.
	EXPECT_EQ(out.cluster[1], 0);
}

// Rule 2, unsupported cluster: a second rectangle x 50..59 that no ellipse
// touches gets nothing, even though its pixels are nearer L than R.
TEST(AssociationTest, UnsupportedClusterGetsNothing)
{
	const cv::Rect far(50, 10, 10, 10);
	const Scene s = make_scene({kWide, far});
	ASSERT_EQ(s.clusters.size(), 2u);
	const int w = s.index_of(kWide), f = s.index_of(far);
	ASSERT_GE(w, 0);
	ASSERT_GE(f, 0);
	Association out;
	associate(s.labels, s.clusters, Hyps{circle(12, 15, kBlock), circle(27, 15, kBlock)}, out);
	EXPECT_TRUE(out.supported[w]);
	EXPECT_FALSE(out.supported[f]);
	EXPECT_EQ(out.shared[0][f], 0);
	EXPECT_EQ(out.shared[1][f], 0);
	EXPECT_EQ(out.shared[0][w], 100);
	EXPECT_EQ(out.shared[1][w], 100);
	EXPECT_EQ(out.cluster[0], w);
	EXPECT_EQ(out.cluster[1], w);
	EXPECT_DOUBLE_EQ(out.assigned[1].n, 100.0);
}

// A hypothesis that touches no cluster: every cluster unsupported, no pick.
TEST(AssociationTest, NoSupportNoCluster)
{
	const Scene s = make_scene({kWide});
	Association out;
	associate(s.labels, s.clusters, Hyps{circle(60, 30, kBlock), std::nullopt}, out);
	EXPECT_FALSE(out.supported[0]);
	EXPECT_EQ(out.cluster[0], -1);
	EXPECT_EQ(out.cluster[1], -1);
	EXPECT_EQ(out.inside[0], 0);
	EXPECT_DOUBLE_EQ(out.assigned[0].n, 0.0);
}

TEST(AssociationTest, NoHypotheses)
{
	const Scene s = make_scene({kWide});
	Association out;
	associate(s.labels, s.clusters, Hyps{}, out);
	EXPECT_EQ(out.cluster[0], -1);
	EXPECT_EQ(out.cluster[1], -1);
	ASSERT_EQ(out.supported.size(), 1u);
	EXPECT_FALSE(out.supported[0]);
	EXPECT_EQ(out.shared[0][0], 0);
}

// Rule 3. R alone: a thin ellipse at (20, 15), alpha 7, beta 0.5. Inside
// needs dy = 0 (dy = 1 gives (1/0.5)^2 = 4) and |dx| < 7: x 14..26 on row 15.
// Cluster A (x 5..14, y 14..16, 30 pixels) holds one inside pixel (14, 15);
// cluster B (x 26..35, y 10..19, 100 pixels) holds one (26, 15). With one
// hypothesis every pixel of a supported cluster is R's, so R shares 30 with
// A and 100 with B and takes B: the most shared pixels, though the inside
// counts tie.
TEST(AssociationTest, HypothesisTakesClusterWithMostSharedPixels)
{
	const cv::Rect a(5, 14, 10, 3), b(26, 10, 10, 10);
	const Scene s = make_scene({a, b});
	ASSERT_EQ(s.clusters.size(), 2u);
	const int ia = s.index_of(a), ib = s.index_of(b);
	ASSERT_GE(ia, 0);
	ASSERT_GE(ib, 0);
	Association out;
	associate(s.labels, s.clusters, Hyps{Ellipse{20, 15, 7, 0.5, 0}, std::nullopt}, out);
	EXPECT_EQ(out.inside[0], 2); // one pixel in each cluster
	EXPECT_TRUE(out.supported[ia]);
	EXPECT_TRUE(out.supported[ib]);
	EXPECT_EQ(out.shared[0][ia], 30);
	EXPECT_EQ(out.shared[0][ib], 100);
	EXPECT_EQ(out.cluster[0], ib);
	EXPECT_EQ(out.cluster[1], -1);
	// Only the chosen cluster's pixels are assigned: 100, mean x = 30.5.
	EXPECT_DOUBLE_EQ(out.assigned[0].n, 100.0);
	EXPECT_DOUBLE_EQ(out.assigned[0].sx, 3050.0);
	// And with the sizes swapped it takes the other one.
	const cv::Rect a2(5, 10, 10, 10), b2(26, 14, 10, 3);
	const Scene s2 = make_scene({a2, b2});
	associate(s2.labels, s2.clusters, Hyps{Ellipse{20, 15, 7, 0.5, 0}, std::nullopt}, out);
	EXPECT_EQ(out.cluster[0], s2.index_of(a2));
	EXPECT_DOUBLE_EQ(out.assigned[0].n, 100.0);
}

// Rule 3 with two hypotheses, each associated with both clusters. A is
// x 10..29, B x 31..50 (column 30 empty, so two components), both y 10..19,
// 200 pixels each. R = (20, 15, r 1.5) holds 9 pixels of A, L = (45, 15,
// r 1.5) 9 of B. Equal radii: outside pixels go to the nearer centre, split
// at x = 32.5. R shares all 200 of A plus B's columns 31, 32 (20); L shares
// B's columns 33..50 (180) and none of A. R takes A (200 > 20), L takes B.
TEST(AssociationTest, TwoHypothesesEachTakeTheirLargerShare)
{
	const cv::Rect b(31, 10, 20, 10);
	const Scene s = make_scene({kWide, b});
	ASSERT_EQ(s.clusters.size(), 2u);
	const int ia = s.index_of(kWide), ib = s.index_of(b);
	ASSERT_GE(ia, 0);
	ASSERT_GE(ib, 0);
	Association out;
	associate(s.labels, s.clusters, Hyps{circle(20, 15, kBlock), circle(45, 15, kBlock)}, out);
	EXPECT_EQ(out.inside[0], 9);
	EXPECT_EQ(out.inside[1], 9);
	EXPECT_TRUE(out.supported[ia]);
	EXPECT_TRUE(out.supported[ib]);
	EXPECT_EQ(out.shared[0][ia], 200);
	EXPECT_EQ(out.shared[0][ib], 20);
	EXPECT_EQ(out.shared[1][ia], 0);
	EXPECT_EQ(out.shared[1][ib], 180);
	EXPECT_EQ(out.cluster[0], ia);
	EXPECT_EQ(out.cluster[1], ib);
	// Only the chosen cluster's pixels count: R's 20 pixels of B are not in
	// its assigned set.
	EXPECT_DOUBLE_EQ(out.assigned[0].n, 200.0);
	EXPECT_DOUBLE_EQ(out.assigned[1].n, 180.0);
	// L's: columns 33..50, sum x = 10 x (33 + ... + 50) = 10 x 747 = 7470.
	EXPECT_DOUBLE_EQ(out.assigned[1].sx, 7470.0);
}

// Four clusters: 0 taken by RIGHT, 2 supported (pixels inside LEFT's ellipse)
// but taken by nobody else, 1 and 3 unsupported. Only 1 and 3 are unclaimed.
TEST(AssociationTest, UnclaimedClustersAreUnsupportedAndUntaken)
{
	handtrack::Association a;
	a.supported = {1, 0, 1, 0};
	a.cluster = {0, -1};
	std::vector<int> out{7, 7};
	handtrack::unclaimed_clusters(a, out);
	EXPECT_EQ(out, (std::vector<int>{1, 3}));
	a.cluster = {0, 3}; // an unsupported cluster a hand still holds is not free
	handtrack::unclaimed_clusters(a, out);
	EXPECT_EQ(out, (std::vector<int>{1}));
}
