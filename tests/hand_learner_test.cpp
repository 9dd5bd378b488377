// The learning stage alone, on a constructed frame: a skin-coloured hand with
// a textured wristband beside a plain skin-coloured disc. Votes are checked
// against a reference computed here with brute-force matching.
#include "handtrack/hand_learner.hpp"
#include "handtrack/row_pool.hpp"
#include "test_data.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cstring>
#include <limits>
#include <string>

namespace
{

using handtrack::Cluster;
using handtrack::HandLearner;
using handtrack::LearningConfig;
using handtrack::Side;

const cv::Scalar kSkinBgr(120, 150, 200);
const cv::Scalar kWall(70, 95, 60);

// The hand: an ellipse of skin with a 4x2 checker band across its lower end.
// The disc: plain skin. Labels: 1 = hand, 2 = disc. Both boxes are exact.
struct Frame {
	cv::Mat bgr, labels;
	std::vector<Cluster> clusters;
};

Frame make_frame(cv::Point hand_at)
{
	Frame f;
	f.bgr.create(180, 240, CV_8UC3);
	f.bgr.setTo(kWall);
	f.labels = cv::Mat::zeros(f.bgr.size(), CV_32S);
	cv::ellipse(f.bgr, hand_at, cv::Size(22, 32), 0, 0, 360, kSkinBgr, cv::FILLED);
	cv::ellipse(f.labels, hand_at, cv::Size(22, 32), 0, 0, 360, cv::Scalar(1), cv::FILLED);
	// The band: black and white squares with a blue mark, across the lower
	// palm; it is no skin, so not part of the cluster.
	const cv::Point band = hand_at + cv::Point(-21, 12);
	for (int r = 0; r < 2; ++r)
		for (int c = 0; c < 6; ++c) {
			const bool dark = (r + c) % 2 == 0;
			const cv::Rect square(band.x + 7 * c, band.y + 7 * r, 7, 7);
			cv::rectangle(f.bgr, square,
				      dark ? cv::Scalar(20, 20, 20) : cv::Scalar(235, 235, 235),
				      cv::FILLED);
			cv::rectangle(f.labels, square, cv::Scalar(0), cv::FILLED);
		}
	cv::circle(f.bgr, band + cv::Point(17, 7), 2, cv::Scalar(200, 60, 0), cv::FILLED);
	const cv::Point disc(180, 70);
	cv::circle(f.bgr, disc, 22, kSkinBgr, cv::FILLED, cv::LINE_AA);
	cv::circle(f.labels, disc, 22, cv::Scalar(2), cv::FILLED);
	for (int label : {1, 2}) {
		Cluster c;
		c.label = label;
		const cv::Mat mask = f.labels == label;
		c.box = cv::boundingRect(mask);
		c.area = cv::countNonZero(mask);
		f.clusters.push_back(c);
	}
	return f;
}

cv::Mat grey_of(const cv::Mat &bgr)
{
	cv::Mat g;
	cv::cvtColor(bgr, g, cv::COLOR_BGR2GRAY);
	return g;
}

LearningConfig config()
{
	LearningConfig c;
	c.capacity = 200;
	c.flann_checks = 1000; // searched through: the reference below is brute force
	return c;
}

// The votes the thesis' rule gives, worked out here independently: SIFT per
// region, brute-force nearest neighbour in the database, the smallest distance
// over all candidates, matches below twice it, 2 on the cluster, 1 off it.
std::vector<int> reference_votes(const HandLearner &learner, Side s, const cv::Mat &grey,
				 const Frame &f, double enlarge, double limit)
{
	const handtrack::FeatureDatabase &db = learner.database(s);
	cv::Ptr<cv::SIFT> sift = cv::SIFT::create();
	struct Match {
		cv::Point at;
		double d;
	};
	std::vector<std::vector<Match>> per(f.clusters.size());
	double smallest = std::numeric_limits<double>::infinity();
	for (size_t i = 0; i < f.clusters.size(); ++i) {
		const cv::Rect r = HandLearner::region(f.clusters[i].box, enlarge, grey.size());
		std::vector<cv::KeyPoint> k;
		cv::Mat d;
		sift->detectAndCompute(grey(r).clone(), cv::noArray(), k, d);
		for (int q = 0; q < d.rows; ++q) {
			double best = std::numeric_limits<double>::infinity();
			for (int e = 0; e < db.capacity(); ++e)
				if (db.live(e)) {
					double s2 = 0;
					for (int j = 0; j < 128; ++j) {
						const double v =
							d.at<float>(q, j) - db.descriptor(e)[j];
						s2 += v * v;
					}
					best = std::min(best, std::sqrt(s2));
				}
			per[i].push_back({cv::Point(cvFloor(r.x + k[size_t(q)].pt.x),
						    cvFloor(r.y + k[size_t(q)].pt.y)),
					  best});
			smallest = std::min(smallest, best);
		}
	}
	std::vector<int> votes(f.clusters.size(), 0);
	for (size_t i = 0; i < f.clusters.size(); ++i)
		for (const Match &m : per[i]) {
			// FLANN's float distances against this double: a hair's tolerance.
			const bool near = m.d < 2 * smallest - 1e-3 || m.d <= smallest + 1e-3;
			if (!near || (limit > 0 && m.d > limit))
				continue;
			votes[i] += f.labels.at<int>(m.at) == f.clusters[i].label ? 2 : 1;
		}
	return votes;
}

} // namespace

TEST(HandLearner, RegionIsTheBoxEnlargedByAQuarterAboutItsCentre)
{
	// 40x80 at (10, 20): 50x100 about the centre (30, 60), so from (5, 10).
	EXPECT_EQ(HandLearner::region({10, 20, 40, 80}, 0.25, {640, 480}),
		  cv::Rect(5, 10, 50, 100));
	// Clipped by the frame.
	EXPECT_EQ(HandLearner::region({0, 0, 40, 80}, 0.25, {640, 480}), cv::Rect(0, 0, 45, 90));
	EXPECT_EQ(HandLearner::region({600, 400, 40, 80}, 0.25, {640, 480}),
		  cv::Rect(595, 390, 45, 90));
}

TEST(HandLearner, TheWristbandOutvotesAPlainSkinDisc)
{
	LearningConfig c = config();
	HandLearner learner(c);
	// Learn the hand where it is in frame 0 ...
	const Frame f0 = make_frame({60, 70});
	const cv::Mat g0 = grey_of(f0.bgr);
	learner.set_frame(g0, nullptr, 1.0, 0);
	const int learnt = learner.learn(Side::Right, f0.labels, f0.clusters[0]);
	ASSERT_GT(learnt, 4) << "the band should give SIFT corners and blobs";
	EXPECT_EQ(learner.database(Side::Right).size(), learnt);
	EXPECT_TRUE(learner.database(Side::Left).empty());
	// ... and vote in frame 1, the hand moved by (5, 3).
	const Frame f1 = make_frame({65, 73});
	const cv::Mat g1 = grey_of(f1.bgr);
	learner.set_frame(g1, nullptr, 1.0, 1);
	std::vector<int> votes;
	learner.vote(Side::Right, f1.labels, f1.clusters, {0, 1}, votes);
	const std::vector<int> expected =
		reference_votes(learner, Side::Right, g1, f1, c.box_enlarge, 0.0);
	EXPECT_EQ(votes, expected);
	ASSERT_EQ(votes.size(), 2u);
	EXPECT_GE(votes[0], 10);
	EXPECT_GT(votes[0], votes[1]) << "hand " << votes[0] << ", disc " << votes[1];
	// The other hand has learnt nothing: no votes at all.
	learner.vote(Side::Left, f1.labels, f1.clusters, {0, 1}, votes);
	EXPECT_EQ(votes, std::vector<int>({0, 0}));
}

TEST(HandLearner, AnAbsoluteMatchLimitKeepsFarMatchesFromVoting)
{
	LearningConfig c = config();
	c.max_match_distance = 150;
	HandLearner learner(c);
	const Frame f0 = make_frame({60, 70});
	learner.set_frame(grey_of(f0.bgr), nullptr, 1.0, 0);
	learner.learn(Side::Right, f0.labels, f0.clusters[0]);
	const Frame f1 = make_frame({65, 73});
	const cv::Mat g1 = grey_of(f1.bgr);
	learner.set_frame(g1, nullptr, 1.0, 1);
	std::vector<int> votes;
	learner.vote(Side::Right, f1.labels, f1.clusters, {0, 1}, votes);
	EXPECT_EQ(votes, reference_votes(learner, Side::Right, g1, f1, c.box_enlarge, 150.0));
	EXPECT_GT(votes[0], 0);
	EXPECT_EQ(votes[1], 0);
}

TEST(HandLearner, FeaturesInBothHandsRegionsJoinNeither)
{
	LearningConfig c = config();
	c.overlap_distance = 1.0; // identical descriptors only
	HandLearner learner(c);
	const Frame f = make_frame({60, 70});
	learner.set_frame(grey_of(f.bgr), nullptr, 1.0, 0);
	const int right = learner.learn(Side::Right, f.labels, f.clusters[0]);
	ASSERT_GT(right, 0);
	// The same region offered to the LEFT hand: every feature is already RIGHT's.
	EXPECT_EQ(learner.learn(Side::Left, f.labels, f.clusters[0]), 0);
	EXPECT_EQ(learner.database(Side::Left).size(), 0);
	EXPECT_EQ(learner.database(Side::Right).size(), 0);
	// Off, the same region goes into both.
	c.overlap_distance = 0.0;
	HandLearner plain(c);
	plain.set_frame(grey_of(f.bgr), nullptr, 1.0, 0);
	EXPECT_EQ(plain.learn(Side::Right, f.labels, f.clusters[0]), right);
	EXPECT_EQ(plain.learn(Side::Left, f.labels, f.clusters[0]), right);
}

TEST(HandLearner, ExtractsARegionOncePerLabelling)
{
	HandLearner learner(config());
	const Frame f = make_frame({60, 70});
	learner.set_frame(grey_of(f.bgr), nullptr, 1.0, 0);
	learner.learn(Side::Right, f.labels, f.clusters[0]);
	std::vector<int> votes;
	learner.vote(Side::Right, f.labels, f.clusters, {0, 1}, votes);
	EXPECT_EQ(learner.sift_runs(), 2); // the hand once, the disc once
	learner.forget_regions();
	learner.vote(Side::Right, f.labels, f.clusters, {0}, votes);
	EXPECT_EQ(learner.sift_runs(), 3);
}

TEST(HandLearner, ARegionOutsideTheFrameGivesNoFeaturesAndNoError)
{
	// A box beyond the frame's edge, read from the processing frame and from a
	// captured frame twice its size: nothing to learn, no votes, no exception.
	for (const bool from_source : {false, true}) {
		LearningConfig c = config();
		c.source_resolution = from_source;
		HandLearner learner(c);
		const Frame f = make_frame({60, 70});
		cv::Mat big;
		cv::resize(f.bgr, big, cv::Size(), 2.0, 2.0);
		learner.set_frame(grey_of(f.bgr), &big, 0.5, 0);
		Cluster outside;
		outside.label = 1;
		outside.box = cv::Rect(500, 400, 20, 20);
		EXPECT_EQ(learner.learn(Side::Right, f.labels, outside), 0);
		std::vector<int> votes;
		learner.vote(Side::Right, f.labels, {outside}, {0}, votes);
		EXPECT_EQ(votes, std::vector<int>({0}));
		EXPECT_EQ(learner.sift_runs(), 0);
	}
}

TEST(HandLearner, ReadsTheCapturedFrameAtItsOwnResolution)
{
	// The same hand in a captured frame twice the processing size: its region
	// is read there (more pixels for SIFT), and keypoints land back on the
	// processing frame's cluster, so the hand still outvotes the disc.
	LearningConfig c = config();
	c.source_resolution = true;
	HandLearner learner(c);
	const Frame f0 = make_frame({60, 70}), f1 = make_frame({65, 73});
	cv::Mat big0, big1;
	cv::resize(f0.bgr, big0, cv::Size(), 2.0, 2.0, cv::INTER_LINEAR);
	cv::resize(f1.bgr, big1, cv::Size(), 2.0, 2.0, cv::INTER_LINEAR);
	learner.set_frame(grey_of(f0.bgr), &big0, 0.5, 0);
	ASSERT_GT(learner.learn(Side::Right, f0.labels, f0.clusters[0]), 4);
	learner.set_frame(grey_of(f1.bgr), &big1, 0.5, 1);
	std::vector<int> votes;
	learner.vote(Side::Right, f1.labels, f1.clusters, {0, 1}, votes);
	EXPECT_GE(votes[0], 10);
	EXPECT_GT(votes[0], votes[1]);
}

// extract() on two threads, each region on whichever band takes it with that band's own
// Sift, against the same calls one region after another on one thread: the same features,
// so the same databases, bit for bit, and the same votes; on real frames (the largest skin
// components of each eval clip's frames 0 and 60, 0 and 12 under emulation, read from the
// captured frame).
TEST(HandLearnerOnTwoThreads, ExtractGivesTheFeaturesOneThreadGives)
{
	LearningConfig c = config();
	c.max_region = 160;
	c.source_resolution = true;
	c.flann_trees = 0;
	handtrack::RowPool pool(2);
	HandLearner serial(c, handtrack::Kernels::Fast), pooled(c, handtrack::Kernels::Fast, &pool);
	int frames = 0, compared = 0;
	// Under emulation a nearer second frame: fewer to decode, the same assertions.
	const int second = handtrack::test::emulated() ? 12 : 60;
	handtrack::test::for_eval_frames({0, second}, [&](const std::string &clip, int i,
							  const cv::Mat &bgr) {
		SCOPED_TRACE(clip + " frame " + std::to_string(i));
		cv::Mat small, grey, stats, centroids, labels;
		cv::resize(bgr, small, cv::Size(bgr.cols / 2, bgr.rows / 2), 0, 0, cv::INTER_AREA);
		cv::cvtColor(small, grey, cv::COLOR_BGR2GRAY);
		const int n =
			cv::connectedComponentsWithStats(handtrack::test::skin_mask_by_hue(small),
							 labels, stats, centroids, 8, CV_32S);
		std::vector<Cluster> clusters;
		for (int l = 1; l < n; ++l) {
			if (stats.at<int>(l, cv::CC_STAT_AREA) < 60)
				continue;
			Cluster k;
			k.label = l;
			k.box = cv::Rect(stats.at<int>(l, cv::CC_STAT_LEFT),
					 stats.at<int>(l, cv::CC_STAT_TOP),
					 stats.at<int>(l, cv::CC_STAT_WIDTH),
					 stats.at<int>(l, cv::CC_STAT_HEIGHT));
			k.area = stats.at<int>(l, cv::CC_STAT_AREA);
			clusters.push_back(k);
		}
		std::sort(clusters.begin(), clusters.end(),
			  [](const Cluster &a, const Cluster &b) { return a.area > b.area; });
		if (clusters.size() > 4)
			clusters.resize(4);
		if (clusters.size() < 2)
			return;
		std::vector<int> all(clusters.size());
		for (size_t k = 0; k < all.size(); ++k)
			all[k] = int(k);
		++frames;
		for (HandLearner *l : {&serial, &pooled}) {
			l->set_frame(grey, &bgr, 0.5, frames);
			if (l == &pooled)
				l->extract(labels, clusters, {0, 1});
			l->learn(Side::Right, labels, clusters[0]);
			l->learn(Side::Left, labels, clusters[1]);
			l->forget_regions();
			if (l == &pooled)
				l->extract(labels, clusters, all);
		}
		for (Side s : {Side::Right, Side::Left}) {
			std::vector<int> one, two;
			serial.vote(s, labels, clusters, all, one);
			pooled.vote(s, labels, clusters, all, two);
			EXPECT_EQ(one, two);
			const handtrack::FeatureDatabase &a = serial.database(s),
							 &b = pooled.database(s);
			ASSERT_EQ(a.size(), b.size());
			for (int e = 0; e < a.capacity(); ++e) {
				ASSERT_EQ(a.live(e), b.live(e));
				if (a.live(e) && std::memcmp(a.descriptor(e), b.descriptor(e),
							     128 * sizeof(float)) == 0)
					++compared;
				else if (a.live(e))
					ADD_FAILURE() << "entry " << e << " differs";
			}
		}
		EXPECT_EQ(serial.sift_runs(), pooled.sift_runs());
	});
	if (frames == 0)
		GTEST_SKIP() << "no eval clips under " << handtrack::test::data_dir();
	EXPECT_GT(compared, 100);
}
