// The detection phase in the tracker (ALGORITHM.md section 2): HandDetector
// (features + classifier of one model file) and what DT does with it.
//
// The DT behaviour is tested with models trained here on the synthetic
// signer, so that what the detector says is known: a model that calls the
// signer's hands hands, and the same data with the labels swapped, which calls
// them not hands. The shipped model is trained on photographs and says little
// about drawn hands, so it is only checked for loading and consistency.
#include "handtrack/config.hpp"
#include "handtrack/hand_classifier.hpp"
#include "handtrack/hand_detector.hpp"
#include "handtrack/hand_features.hpp"
#include "handtrack/synthetic_scene.hpp"
#include "handtrack/tracker.hpp"

#include "daemon_harness.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <filesystem>

using namespace handtrack;
using handtrack::test::TempDir;
namespace fs = std::filesystem;

namespace
{

// A box of the hand's reach around a synthetic hand's centre, at 640x480.
[[maybe_unused]] cv::Rect hand_box(const cv::Point2d &c)
{
	return cv::Rect(cvRound(c.x) - 40, cvRound(c.y) - 40, 80, 80) & cv::Rect(0, 0, 640, 480);
}

// Rows from what the tracker itself asks about in the "basic" scene, at
// processing size: the components of the foreground-skin and of the skin
// images, label 1 when a hand's true centre lies in the component's box, 0
// otherwise; and the face, the neck below it and background boxes, label 0.
// swap: the labels the other way round.
std::string train_synthetic_model(const fs::path &dir, bool swap)
{
	const FeatureSpec spec{LbpVariant::Extended, FeatureForm::Global, true};
	FeatureExtractor features(spec);
	SyntheticScene scene("basic");
	std::string error;
	auto tracker = Tracker::create(Config::defaults(), &error);
	EXPECT_TRUE(tracker) << error;
	cv::Mat frame, rows;
	std::vector<int> labels;
	std::vector<float> row(size_t(features.length()));
	int positives = 0;
	for (int i = 0; tracker && i < scene.frame_count(); ++i) {
		SceneTruth truth;
		scene.render(i, frame, truth);
		tracker->process(frame);
		const TrackerDebug &d = tracker->debug();
		const double k = double(d.frame.cols) / frame.cols;
		auto add = [&](const cv::Rect &box, int label) {
			features.compute(d.frame, box, row.data());
			rows.push_back(cv::Mat(1, int(row.size()), CV_32F, row.data()).clone());
			labels.push_back(swap ? 1 - label : label);
		};
		for (const cv::Mat &binary : {d.fg_skin, d.skin}) {
			cv::Mat components, stats, centroids;
			const int n = cv::connectedComponentsWithStats(binary, components, stats,
								       centroids, 8, CV_32S);
			for (int l = 1; l < n; ++l) {
				if (stats.at<int>(l, cv::CC_STAT_AREA) < 20)
					continue;
				const cv::Rect box(stats.at<int>(l, cv::CC_STAT_LEFT),
						   stats.at<int>(l, cv::CC_STAT_TOP),
						   stats.at<int>(l, cv::CC_STAT_WIDTH),
						   stats.at<int>(l, cv::CC_STAT_HEIGHT));
				int label = 0;
				for (const HandTruth *h : {&truth.right, &truth.left})
					label |= h->visible &&
						 box.contains(cv::Point(int(h->centre.x * k),
									int(h->centre.y * k)));
				positives += label;
				add(box, label);
			}
		}
		const cv::Rect face(int(truth.face.x * k), int(truth.face.y * k),
				    int(truth.face.width * k), int(truth.face.height * k));
		add(face, 0);
		add(cv::Rect(face.x, face.br().y, face.width, face.height / 2), 0);
		for (int y = 0; y + 40 <= d.frame.rows; y += 50)
			for (int x = 0; x + 40 <= d.frame.cols; x += 50)
				add(cv::Rect(x, y, 40, 40), 0);
	}
	EXPECT_GT(positives, 50);
	EXPECT_GT(int(labels.size()), positives);
	ClassifierSpec cs;
	cs.trees = 20;
	auto model = HandClassifier::train(spec, cs, rows, labels, {}, &error);
	EXPECT_TRUE(model) << error;
	const fs::path path = dir / (swap ? "swapped.yml.gz" : "hands.yml.gz");
	EXPECT_TRUE(model && model->save(path.string(), &error)) << error;
	return path.string();
}

struct TrackRun {
	int frames = 0;
	int within_10px = 0;   // hand estimates within 10 px of a visible hand's truth
	int tracked = 0;       // hand reports in state tracked
	int restarted = 0;     // tracked reports of a hand (re)started this frame
	double worst_px = 0.0; // of visible, unoccluded hands
};

TrackRun track_basic(Config config)
{
	std::string error;
	auto tracker = Tracker::create(config, &error);
	EXPECT_TRUE(tracker) << error;
	TrackRun run;
	if (!tracker)
		return run;
	SyntheticScene scene("basic");
	cv::Mat frame;
	for (int i = 0; i < scene.frame_count(); ++i) {
		SceneTruth truth;
		scene.render(i, frame, truth);
		const FrameResult r = tracker->process(frame);
		++run.frames;
		for (Side s : kSides) {
			const HandEstimate &h = r.hands[index(s)];
			const HandTruth &t = s == Side::Right ? truth.right : truth.left;
			if (h.state == HandState::Tracked) {
				++run.tracked;
				run.restarted += h.pixels == 0;
			}
			if (!t.visible || h.state == HandState::Lost || i < 10)
				continue;
			const double d =
				std::hypot(h.ellipse.cx - t.centre.x, h.ellipse.cy - t.centre.y);
			run.worst_px = std::max(run.worst_px, d);
			run.within_10px += d <= 10.0;
		}
	}
	return run;
}

Config dt(const std::string &model, bool gate, int verify_misses)
{
	Config c = Config::defaults();
	c.mode = Mode::DT;
	c.detection.model = model;
	c.detection.start_only_hands = gate;
	c.detection.verify_misses = verify_misses;
	return c;
}

class DetectionPhase : public ::testing::Test
{
protected:
	static void SetUpTestSuite()
	{
		dir_ = new TempDir();
		hands_model_ = new std::string(train_synthetic_model(dir_->path(), false));
		swapped_model_ = new std::string(train_synthetic_model(dir_->path(), true));
		t_run_ = new TrackRun(track_basic(Config::defaults()));
	}
	static void TearDownTestSuite()
	{
		delete t_run_;
		delete swapped_model_;
		delete hands_model_;
		delete dir_;
	}
	static TempDir *dir_;
	static std::string *hands_model_, *swapped_model_;
	static TrackRun *t_run_;
};
TempDir *DetectionPhase::dir_ = nullptr;
std::string *DetectionPhase::hands_model_ = nullptr;
std::string *DetectionPhase::swapped_model_ = nullptr;
TrackRun *DetectionPhase::t_run_ = nullptr;

TEST_F(DetectionPhase, GateThatKnowsTheHandsTracksThemAsTDoes)
{
	const TrackRun run = track_basic(dt(*hands_model_, true, 1));
	ASSERT_GT(t_run_->within_10px, 100) << "T itself no longer tracks the basic scene";
	// Every check passes, so DT takes the same clusters T takes.
	EXPECT_EQ(run.within_10px, t_run_->within_10px);
	EXPECT_EQ(run.tracked, t_run_->tracked);
	EXPECT_LE(run.worst_px, 10.0);
}

TEST_F(DetectionPhase, GateStartsNoHandOnClustersItCallsNoHand)
{
	// The same scene, a detector that calls the hands no hands: the thesis'
	// rule starts nothing at all.
	const TrackRun run = track_basic(dt(*swapped_model_, true, 1));
	EXPECT_EQ(run.tracked, 0);
	EXPECT_EQ(run.within_10px, 0);
}

TEST_F(DetectionPhase, VerificationDropsEveryHandTheDetectorRejects)
{
	// Not gated, so the start rule restarts the hands each frame; verified every
	// frame, so each one is dropped at its next check: every tracked report is
	// of a hand started that frame. Without verification they are kept.
	const TrackRun verified = track_basic(dt(*swapped_model_, false, 1));
	EXPECT_GT(verified.tracked, 100);
	// The 20-tree model is not perfect on the tracker's clusters, whose boxes
	// differ a little from the components it was trained on: a check it gets
	// wrong keeps a hand for a frame (seen: 1 of 121).
	EXPECT_GE(verified.restarted, verified.tracked * 95 / 100);
	const TrackRun kept = track_basic(dt(*swapped_model_, false, 0));
	EXPECT_LT(kept.restarted, 10);
	EXPECT_EQ(kept.within_10px, t_run_->within_10px);
}

TEST(HandDetector, ShippedModelScoresAsItsFeaturesAndClassifier)
{
	std::string error;
	auto detector = HandDetector::load("", &error);
	ASSERT_TRUE(detector) << error;
	auto classifier = HandClassifier::load(default_model_path(), &error);
	ASSERT_TRUE(classifier) << error;
	EXPECT_EQ(detector->classifier().features(), classifier->features());

	SyntheticScene scene("basic");
	cv::Mat frame;
	SceneTruth truth;
	scene.render(20, frame, truth);
	FeatureExtractor features(classifier->features());
	std::vector<float> row(size_t(features.length()));
	for (const cv::Rect &box :
	     {hand_box(truth.right.centre), truth.face, cv::Rect(0, 0, 64, 64)}) {
		ASSERT_TRUE(features.compute(frame, box, row.data()));
		EXPECT_EQ(detector->score(frame, box), classifier->score(row.data())) << box;
	}
	// A margin grows the box by that fraction of its size on each side.
	const cv::Rect box(200, 100, 40, 60);
	ASSERT_TRUE(features.compute(frame, cv::Rect(190, 85, 60, 90), row.data()));
	EXPECT_EQ(detector->score(frame, box, 0.25), classifier->score(row.data()));
}

TEST(HandDetector, MissingModelNamesTheFile)
{
	std::string error;
	EXPECT_FALSE(HandDetector::load("/nonexistent/model.yml.gz", &error));
	EXPECT_NE(error.find("/nonexistent/model.yml.gz"), std::string::npos) << error;

	Config c = Config::defaults();
	c.mode = Mode::DT;
	c.detection.model = "/nonexistent/model.yml.gz";
	EXPECT_FALSE(Tracker::create(c, &error));
	EXPECT_NE(error.find("/nonexistent/model.yml.gz"), std::string::npos) << error;
	c.mode = Mode::T; // T needs no model
	EXPECT_TRUE(Tracker::create(c, &error)) << error;
}

} // namespace
