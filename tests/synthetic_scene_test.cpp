#include "handtrack/synthetic_scene.hpp"

#include <gtest/gtest.h>

#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/objdetect.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

using handtrack::SceneTruth;
using handtrack::SyntheticScene;

namespace
{

constexpr const char *kCascade =
	"/usr/share/opencv4/haarcascades/haarcascade_frontalface_default.xml";

// The library finds shared/data only through $HANDTRACK_DATA or the working directory;
// ctest runs from the build directory, so point it at the source tree's data before any
// test asks for the scene list (whose "rwth" entry says where its motion came from).
[[maybe_unused]] const bool kDataDirectorySet = [] {
#ifdef HANDTRACK_SOURCE_DIR
	const std::filesystem::path data =
		std::filesystem::path(HANDTRACK_SOURCE_DIR) / "../shared/data";
	std::error_code error;
	if (std::getenv("HANDTRACK_DATA") == nullptr && std::filesystem::is_directory(data, error))
		return setenv("HANDTRACK_DATA", data.c_str(), 0) == 0;
#endif
	return false;
}();

std::vector<std::string> scene_names()
{
	std::vector<std::string> names;
	for (const handtrack::SceneInfo &info : SyntheticScene::scenes())
		names.push_back(info.name);
	return names;
}

// A plain HSV skin rule, written independently of the renderer: hue red-orange, moderate
// saturation, not dark. The shirt, hair and blue-grey wall all fail it.
cv::Mat skin_pixels(const cv::Mat &bgr)
{
	cv::Mat hsv, skin;
	cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
	cv::inRange(hsv, cv::Scalar(0, 50, 80), cv::Scalar(25, 200, 255), skin);
	return skin;
}

// The YCrCb skin rule (Cr in [133, 173], Cb in [77, 127]), the other common test.
cv::Mat ycrcb_skin_pixels(const cv::Mat &bgr)
{
	cv::Mat ycrcb, skin;
	cv::cvtColor(bgr, ycrcb, cv::COLOR_BGR2YCrCb);
	cv::inRange(ycrcb, cv::Scalar(0, 133, 77), cv::Scalar(255, 173, 127), skin);
	return skin;
}

// Where the renderer puts a point of its 640x480 design space in a frame of `size`.
cv::Point2d design_to_pixels(cv::Point2d design, cv::Size size)
{
	const double scale = std::min(size.width / 640.0, size.height / 480.0);
	const cv::Point2d origin((size.width - 640.0 * scale) / 2.0,
				 (size.height - 480.0 * scale) / 2.0);
	return origin + design * scale;
}

// "wristband": the static ball, in design units, shown from frame 20 on.
const cv::Point2d kWristbandBall(150.0, 400.0);
constexpr double kWristbandBallRadius = 22.0;

double iou(const cv::Rect &a, const cv::Rect &b)
{
	const double overlap = (a & b).area();
	return overlap / (a.area() + b.area() - overlap);
}

bool identical(const cv::Mat &a, const cv::Mat &b)
{
	return a.size() == b.size() && a.type() == b.type() && cv::norm(a, b, cv::NORM_INF) == 0.0;
}

void expect_same_truth(const SceneTruth &a, const SceneTruth &b, int frame)
{
	EXPECT_EQ(a.right.centre, b.right.centre) << "frame " << frame;
	EXPECT_EQ(a.left.centre, b.left.centre) << "frame " << frame;
	EXPECT_EQ(a.right.visible, b.right.visible) << "frame " << frame;
	EXPECT_EQ(a.left.visible, b.left.visible) << "frame " << frame;
	EXPECT_EQ(a.right.occluded_fraction, b.right.occluded_fraction) << "frame " << frame;
	EXPECT_EQ(a.left.occluded_fraction, b.left.occluded_fraction) << "frame " << frame;
	EXPECT_EQ(a.face, b.face) << "frame " << frame;
	EXPECT_EQ(a.face_frontal, b.face_frontal) << "frame " << frame;
}

struct Detection {
	int frontal_frames = 0;
	int found = 0; // frontal frames where a detection overlaps the truth with IoU > 0.5
	int turned_frames = 0;
	int found_while_turned = 0;
};

// Runs the cascade the way the tracker does; `shrink` > 1 resizes the rendered frame
// first, as a detector working on a downscaled copy would.
Detection detect_faces(const SyntheticScene &scene, cv::CascadeClassifier &cascade, double shrink,
		       bool equalise, int stride = 1, int first = 0, int end = -1)
{
	Detection result;
	const int min_side = cvRound(48.0 * scene.size().width / 640.0 / shrink);
	end = end < 0 ? scene.frame_count() : std::min(end, scene.frame_count());
	for (int i = first; i < end; i += stride) {
		cv::Mat bgr, grey;
		SceneTruth truth;
		scene.render(i, bgr, truth);
		cv::Rect face = truth.face;
		if (shrink != 1.0) {
			cv::resize(bgr, bgr, cv::Size(), 1.0 / shrink, 1.0 / shrink,
				   cv::INTER_AREA);
			face = cv::Rect(cvRound(face.x / shrink), cvRound(face.y / shrink),
					cvRound(face.width / shrink),
					cvRound(face.height / shrink));
		}
		cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
		if (equalise)
			cv::equalizeHist(grey, grey);
		std::vector<cv::Rect> faces;
		cascade.detectMultiScale(grey, faces, 1.1, 3, 0, cv::Size(min_side, min_side));
		const bool found = std::any_of(faces.begin(), faces.end(), [&](const cv::Rect &r) {
			return iou(r, face) > 0.5;
		});
		if (truth.face_frontal) {
			++result.frontal_frames;
			result.found += found;
		} else {
			++result.turned_frames;
			result.found_while_turned += found;
		}
	}
	return result;
}

} // namespace

TEST(SyntheticScene, ListsItsScenes)
{
	const std::set<std::string> expected{"basic",     "crossing",   "occlusion",
					     "still",     "distractor", "illumination",
					     "face_turn", "rwth",       "wristband"};
	const std::vector<std::string> names = scene_names();
	EXPECT_EQ(std::set<std::string>(names.begin(), names.end()), expected);
	for (const handtrack::SceneInfo &info : SyntheticScene::scenes()) {
		EXPECT_FALSE(info.description.empty()) << info.name;
		EXPECT_TRUE(SyntheticScene::exists(info.name, nullptr)) << info.name;
	}
}

TEST(SyntheticScene, UnknownNameFailsAndNamesTheValidScenes)
{
	std::string error;
	EXPECT_FALSE(SyntheticScene::exists("crosing", &error));
	EXPECT_NE(error.find("crosing"), std::string::npos) << error;
	for (const std::string &name : scene_names())
		EXPECT_NE(error.find(name), std::string::npos)
			<< "'" << name << "' missing from: " << error;
	EXPECT_FALSE(SyntheticScene::exists("", nullptr));
	EXPECT_THROW(SyntheticScene("crosing"), std::invalid_argument);
}

TEST(SyntheticScene, EverySceneRendersAtBothSizes)
{
	for (const std::string &name : scene_names()) {
		for (const cv::Size size : {cv::Size(640, 480), cv::Size(320, 240)}) {
			const SyntheticScene scene(name, size);
			SCOPED_TRACE(name + " at " + std::to_string(size.width));
			EXPECT_EQ(scene.name(), name);
			EXPECT_EQ(scene.size(), size);
			EXPECT_DOUBLE_EQ(scene.fps(), 30.0);
			EXPECT_GE(scene.frame_count(), 90);
			// "wristband" needs longer: a dart, an exit at the bottom and a return.
			EXPECT_LE(scene.frame_count(), name == "wristband" ? 200 : 150);
			const cv::Rect frame(cv::Point(), size);
			for (const int i : {0, scene.frame_count() / 2, scene.frame_count() - 1}) {
				cv::Mat bgr;
				SceneTruth truth;
				scene.render(i, bgr, truth);
				ASSERT_EQ(bgr.type(), CV_8UC3);
				ASSERT_EQ(bgr.size(), size);
				EXPECT_EQ(truth.face & frame, truth.face);
				// Face about 90-110 px wide at 640x480, centred, in the upper part.
				EXPECT_NEAR(truth.face.width * 640.0 / size.width, 100.0, 10.0);
				EXPECT_NEAR(truth.face.x + truth.face.width / 2.0, size.width / 2.0,
					    2.0);
				EXPECT_LT(truth.face.y + truth.face.height, size.height / 2);
				for (const handtrack::HandTruth *hand :
				     {&truth.right, &truth.left}) {
					EXPECT_GE(hand->occluded_fraction, 0.0);
					EXPECT_LE(hand->occluded_fraction, 1.0);
					if (hand->visible) {
						EXPECT_TRUE(frame.contains(
							cv::Point(cvRound(hand->centre.x),
								  cvRound(hand->centre.y))));
					}
				}
			}
			cv::Mat bgr;
			SceneTruth truth;
			EXPECT_THROW(scene.render(scene.frame_count(), bgr, truth),
				     std::out_of_range);
			EXPECT_THROW(scene.render(-1, bgr, truth), std::out_of_range);
		}
	}
}

TEST(SyntheticScene, SameFrameTwiceIsIdentical)
{
	for (const std::string &name : scene_names()) {
		const SyntheticScene scene(name);
		const int i = scene.frame_count() / 2;
		cv::Mat first, second;
		SceneTruth a, b;
		scene.render(i, first, a);
		scene.render(i, second, b);
		EXPECT_TRUE(identical(first, second)) << name;
		expect_same_truth(a, b, i);
		// A second instance draws the same textures: nothing depends on time or address.
		const SyntheticScene again(name);
		again.render(i, second, b);
		EXPECT_TRUE(identical(first, second)) << name;
		expect_same_truth(a, b, i);
	}
}

TEST(SyntheticScene, OutOfOrderRenderingMatchesInOrder)
{
	for (const std::string name :
	     {"basic", "crossing", "occlusion", "distractor", "face_turn", "wristband"}) {
		const SyntheticScene forward(name);
		const SyntheticScene backward(name);
		const int n = forward.frame_count();
		std::vector<cv::Mat> frames(n);
		std::vector<SceneTruth> truths(n);
		for (int i = 0; i < n; ++i)
			forward.render(i, frames[i], truths[i]);
		// Backwards, then a jump back into the middle: no state may carry over, not
		// even in the buffers a source keeps from frame to frame.
		std::vector<int> order;
		for (int i = n - 1; i >= 0; i -= 7)
			order.push_back(i);
		order.push_back(n / 2);
		SyntheticScene::Buffers buffers;
		for (const int i : order) {
			cv::Mat bgr;
			SceneTruth truth;
			backward.render(i, bgr, truth, buffers);
			EXPECT_TRUE(identical(bgr, frames[i])) << name << " frame " << i;
			expect_same_truth(truth, truths[i], i);
		}
	}
}

// The truth must be the centroid of the pixels the hand really occupies. Find the hand
// as the connected patch of skin-coloured pixels under the truth centre and compare: a
// centre off the hand finds no patch; a centre on the hand but wrong misses the centroid.
TEST(SyntheticScene, TruthCentreIsTheCentroidOfTheSkinPixels)
{
	for (const cv::Size size : {cv::Size(640, 480), cv::Size(320, 240)}) {
		const SyntheticScene scene("basic", size);
		const double area_scale = size.area() / (640.0 * 480.0);
		for (int i = 0; i < scene.frame_count(); i += 20) {
			cv::Mat bgr, labels, stats, centroids;
			SceneTruth truth;
			scene.render(i, bgr, truth);
			cv::connectedComponentsWithStats(skin_pixels(bgr), labels, stats, centroids,
							 8);
			for (const handtrack::HandTruth *hand : {&truth.right, &truth.left}) {
				SCOPED_TRACE("frame " + std::to_string(i) + " at " +
					     std::to_string(size.width));
				ASSERT_TRUE(hand->visible);
				ASSERT_EQ(hand->occluded_fraction, 0.0);
				const int label = labels.at<int>(cvRound(hand->centre.y),
								 cvRound(hand->centre.x));
				ASSERT_NE(label, 0)
					<< "no skin under the truth centre " << hand->centre;
				// Hand-sized: palm 40x50 plus fingers, not the face or a stray
				// speck.
				const int area = stats.at<int>(label, cv::CC_STAT_AREA);
				EXPECT_GT(area, 1800 * area_scale);
				EXPECT_LT(area, 4000 * area_scale);
				const cv::Point2d measured(centroids.at<double>(label, 0),
							   centroids.at<double>(label, 1));
				// Exact up to rounding: every hand pixel is skin, and nothing next
				// to it is.
				EXPECT_NEAR(measured.x, hand->centre.x, 0.05);
				EXPECT_NEAR(measured.y, hand->centre.y, 0.05);
			}
			EXPECT_NE(labels.at<int>(cvRound(truth.right.centre.y),
						 cvRound(truth.right.centre.x)),
				  labels.at<int>(cvRound(truth.left.centre.y),
						 cvRound(truth.left.centre.x)))
				<< "the hands should be apart in 'basic'";
		}
	}
}

// Skin colour belongs to the person only: the wall at either side of the torso (and the
// picture on it) has none, in any scene but "distractor", and in "wristband" none outside
// its ball (which sits in front of the torso's left edge, half over the wall, on purpose).
TEST(SyntheticScene, BackgroundIsNotSkinColoured)
{
	for (const std::string &name : scene_names()) {
		if (name == "distractor")
			continue;
		const SyntheticScene scene(name);
		for (const int i : {0, scene.frame_count() / 2}) {
			cv::Mat bgr;
			SceneTruth truth;
			scene.render(i, bgr, truth);
			cv::Mat skin = skin_pixels(bgr);
			if (name == "wristband")
				cv::circle(skin, design_to_pixels(kWristbandBall, bgr.size()),
					   cvCeil(kWristbandBallRadius) + 1, cv::Scalar(0),
					   cv::FILLED);
			EXPECT_EQ(cv::countNonZero(skin(cv::Rect(0, 0, 150, 480))), 0)
				<< name << " " << i;
			EXPECT_EQ(cv::countNonZero(skin(cv::Rect(490, 0, 150, 480))), 0)
				<< name << " " << i;
		}
	}
}

TEST(SyntheticScene, CascadeFindsTheFrontalFace)
{
	cv::CascadeClassifier cascade;
	if (!std::filesystem::exists(kCascade) || !cascade.load(kCascade))
		GTEST_SKIP() << "OpenCV's frontal face cascade is not installed at " << kCascade;
	const SyntheticScene scene("basic", {640, 480});
	for (const double shrink : {1.0, 2.0}) {
		const Detection d = detect_faces(scene, cascade, shrink, false);
		ASSERT_EQ(d.frontal_frames, scene.frame_count());
		EXPECT_GE(d.found, 0.95 * d.frontal_frames)
			<< "at " << 640 / shrink << "x" << 480 / shrink << ": found in " << d.found
			<< " of " << d.frontal_frames << " frames";
	}
}

// The same with an equalised histogram (as some detectors do) and with the scene rendered
// at 320x240 directly; every fourth frame, as the cascade is slow.
TEST(SyntheticScene, CascadeFindsTheFrontalFaceInVariants)
{
	cv::CascadeClassifier cascade;
	if (!std::filesystem::exists(kCascade) || !cascade.load(kCascade))
		GTEST_SKIP() << "OpenCV's frontal face cascade is not installed at " << kCascade;
	const SyntheticScene full("basic", {640, 480});
	const SyntheticScene small("basic", {320, 240});
	struct Case {
		const SyntheticScene &scene;
		double shrink;
		bool equalise;
		const char *what;
	};
	for (const Case &c : {Case{full, 1.0, true, "640x480 equalised"},
			      Case{full, 2.0, true, "640x480 resized to 320x240, equalised"},
			      Case{small, 1.0, false, "rendered at 320x240"},
			      Case{small, 1.0, true, "rendered at 320x240, equalised"}}) {
		const Detection d = detect_faces(c.scene, cascade, c.shrink, c.equalise, 4);
		ASSERT_GT(d.frontal_frames, 0);
		EXPECT_GE(d.found, 0.95 * d.frontal_frames)
			<< c.what << ": found in " << d.found << " of " << d.frontal_frames
			<< " frames";
	}
}

TEST(SyntheticScene, CascadeMissesTheTurnedHead)
{
	cv::CascadeClassifier cascade;
	if (!std::filesystem::exists(kCascade) || !cascade.load(kCascade))
		GTEST_SKIP() << "OpenCV's frontal face cascade is not installed at " << kCascade;
	const SyntheticScene scene("face_turn");
	// The middle third holds the whole turn and frontal frames either side of it.
	const int third = scene.frame_count() / 3;
	const Detection d = detect_faces(scene, cascade, 1.0, false, 1, third, 2 * third);
	ASSERT_GE(d.turned_frames, 15);
	EXPECT_GE(d.found, 0.95 * d.frontal_frames) << d.found << " of " << d.frontal_frames;
	EXPECT_EQ(d.found_while_turned, 0) << "of " << d.turned_frames << " turned frames";
}

// The tracker learns its skin colour from a disc at the centre of the detected face.
TEST(SyntheticScene, FaceCentreIsMostlyPlainSkin)
{
	cv::CascadeClassifier cascade;
	if (!std::filesystem::exists(kCascade) || !cascade.load(kCascade))
		GTEST_SKIP() << "OpenCV's frontal face cascade is not installed at " << kCascade;
	for (const cv::Size size : {cv::Size(640, 480), cv::Size(320, 240)}) {
		const SyntheticScene scene("basic", size);
		cv::Mat bgr, grey;
		SceneTruth truth;
		scene.render(0, bgr, truth);
		cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
		std::vector<cv::Rect> faces;
		const int min_side = cvRound(48.0 * size.width / 640.0);
		cascade.detectMultiScale(grey, faces, 1.1, 3, 0, cv::Size(min_side, min_side));
		ASSERT_FALSE(faces.empty());
		const cv::Rect face = *std::max_element(
			faces.begin(), faces.end(),
			[](const cv::Rect &a, const cv::Rect &b) { return a.area() < b.area(); });
		cv::Mat disc = cv::Mat::zeros(bgr.size(), CV_8U);
		cv::circle(disc, (face.tl() + face.br()) / 2, cvRound(0.2 * face.width),
			   cv::Scalar(255), cv::FILLED);
		const cv::Mat skin = skin_pixels(bgr) & disc;
		const double fraction =
			static_cast<double>(cv::countNonZero(skin)) / cv::countNonZero(disc);
		EXPECT_GT(fraction, 0.85) << "at " << size.width << "x" << size.height;
	}
}

TEST(SyntheticScene, CrossingHandsReallyCross)
{
	const SyntheticScene scene("crossing");
	cv::Mat bgr;
	SceneTruth truth;
	scene.render(0, bgr, truth);
	EXPECT_LT(truth.right.centre.x + 100.0, truth.left.centre.x) << "should start well apart";
	int swaps = 0;
	bool right_was_left = true;
	double widest_crossed = 0.0;
	for (int i = 0; i < scene.frame_count(); ++i) {
		scene.render(i, bgr, truth);
		const double right_of_left = truth.right.centre.x - truth.left.centre.x;
		widest_crossed = std::max(widest_crossed, right_of_left);
		const bool right_is_left = right_of_left < 0.0;
		swaps += right_is_left != right_was_left;
		right_was_left = right_is_left;
		EXPECT_TRUE(truth.right.visible && truth.left.visible) << "frame " << i;
	}
	EXPECT_GT(widest_crossed, 100.0) << "the right hand should end up well right of the left";
	EXPECT_EQ(swaps, 2) << "cross over, then back";
	EXPECT_TRUE(right_was_left) << "should end on its own side";
}

TEST(SyntheticScene, StillHandDoesNotMoveForTwoSeconds)
{
	const SyntheticScene scene("still");
	cv::Mat bgr, first_frame;
	SceneTruth first, truth;
	scene.render(0, first_frame, first);
	double left_travel = 0.0;
	for (int i = 1; i < 60; ++i) {
		scene.render(i, bgr, truth);
		EXPECT_EQ(truth.right.centre, first.right.centre) << "frame " << i;
		left_travel =
			std::max(left_travel, cv::norm(truth.left.centre - first.left.centre));
	}
	EXPECT_GT(left_travel, 20.0) << "the other hand should move meanwhile";
	double right_travel = 0.0;
	for (int i = 60; i < scene.frame_count(); ++i) {
		scene.render(i, bgr, truth);
		right_travel =
			std::max(right_travel, cv::norm(truth.right.centre - first.right.centre));
	}
	EXPECT_GT(right_travel, 20.0) << "and then the still hand moves";
}

TEST(SyntheticScene, OcclusionHidesOneHandCompletely)
{
	const SyntheticScene scene("occlusion");
	int hidden = 0, longest_run = 0, run = 0;
	cv::Point2d previous;
	for (int i = 0; i < scene.frame_count(); ++i) {
		cv::Mat bgr;
		SceneTruth truth;
		scene.render(i, bgr, truth);
		EXPECT_TRUE(truth.right.visible) << "the front hand, frame " << i;
		EXPECT_EQ(truth.right.occluded_fraction, 0.0) << "frame " << i;
		if (!truth.left.visible) {
			EXPECT_EQ(truth.left.occluded_fraction, 1.0) << "frame " << i;
			++hidden;
			longest_run = std::max(longest_run, ++run);
		} else {
			EXPECT_LT(truth.left.occluded_fraction, 1.0) << "frame " << i;
			run = 0;
		}
		// The full-shape centre keeps moving smoothly while the hand is hidden.
		if (i > 0) {
			EXPECT_LT(cv::norm(truth.left.centre - previous), 3.0) << "frame " << i;
		} else {
			EXPECT_EQ(truth.left.occluded_fraction, 0.0);
		}
		previous = truth.left.centre;
	}
	EXPECT_GE(longest_run, 5) << "several consecutive fully hidden frames";
	EXPECT_LE(hidden, 30);
}

TEST(SyntheticScene, FaceTurnsAwayInTheMiddle)
{
	const SyntheticScene scene("face_turn");
	std::vector<int> turned;
	for (int i = 0; i < scene.frame_count(); ++i) {
		cv::Mat bgr;
		SceneTruth truth;
		scene.render(i, bgr, truth);
		if (!truth.face_frontal)
			turned.push_back(i);
	}
	ASSERT_GE(turned.size(), 15u);
	ASSERT_LE(turned.size(), 25u);
	EXPECT_EQ(turned.back() - turned.front() + 1, static_cast<int>(turned.size())) << "one run";
	EXPECT_GT(turned.front(), scene.frame_count() / 4);
	EXPECT_LT(turned.back(), scene.frame_count() * 3 / 4);
}

TEST(SyntheticScene, IlluminationDriftsAboutTwentyPercent)
{
	const SyntheticScene scene("illumination");
	double darkest = 1e9, brightest = 0.0;
	for (int i = 0; i < scene.frame_count(); i += 5) {
		cv::Mat bgr;
		SceneTruth truth;
		scene.render(i, bgr, truth);
		// The wall above the picture and left of the head: never covered by a hand.
		const double level = cv::mean(bgr(cv::Rect(60, 10, 150, 60)))[0];
		darkest = std::min(darkest, level);
		brightest = std::max(brightest, level);
	}
	EXPECT_GT(brightest / darkest, 1.35);
	EXPECT_LT(brightest / darkest, 1.6);
}

TEST(SyntheticScene, DistractorIsSkinColouredAndAwayFromTheHands)
{
	const SyntheticScene plain("basic"), distracted("distractor");
	int frames_with_ball = 0;
	for (int i = 0; i < distracted.frame_count(); i += 10) {
		cv::Mat with, without;
		SceneTruth truth, unused;
		distracted.render(i, with, truth);
		plain.render(i, without, unused);
		// Only the ball may differ from "basic" (same hands, same wall).
		cv::Mat changed;
		cv::compare(skin_pixels(with), skin_pixels(without), changed, cv::CMP_NE);
		const int ball_pixels = cv::countNonZero(changed);
		if (ball_pixels == 0)
			continue;
		++frames_with_ball;
		EXPECT_GT(ball_pixels, 600) << "frame " << i;
		const cv::Rect ball = cv::boundingRect(changed);
		for (const handtrack::HandTruth *hand : {&truth.right, &truth.left}) {
			const cv::Point2d ball_centre(ball.x + ball.width / 2.0,
						      ball.y + ball.height / 2.0);
			EXPECT_GT(cv::norm(ball_centre - hand->centre), 120.0) << "frame " << i;
		}
		EXPECT_EQ((ball & truth.face).area(), 0) << "frame " << i;
	}
	EXPECT_GE(frames_with_ball, distracted.frame_count() / 10 - 1);
}

TEST(SyntheticScene, RwthFollowsTheRecordingOrSaysItFellBack)
{
	const auto &list = SyntheticScene::scenes();
	const auto rwth =
		std::find_if(list.begin(), list.end(),
			     [](const handtrack::SceneInfo &info) { return info.name == "rwth"; });
	ASSERT_NE(rwth, list.end());
	const bool fallback = rwth->description.find("FALLBACK") != std::string::npos;
	const SyntheticScene scene("rwth");
	double crossed = -1e9;
	for (int i = 0; i < scene.frame_count(); ++i) {
		cv::Mat bgr;
		SceneTruth truth;
		scene.render(i, bgr, truth);
		crossed = std::max(crossed, truth.right.centre.x - truth.left.centre.x);
		// Below the face, so the face stays detectable throughout.
		EXPECT_GT(truth.right.centre.y, truth.face.y + truth.face.height) << "frame " << i;
		EXPECT_GT(truth.left.centre.y, truth.face.y + truth.face.height) << "frame " << i;
	}
	EXPECT_GT(crossed, 0.0) << "the right hand crosses over the left at least once";
	if (fallback) {
		EXPECT_EQ(scene.frame_count(), 120);
		std::cout << "[ NOTE     ] rwth used its fallback: " << rwth->description << "\n";
	} else {
		EXPECT_NE(rwth->description.find("RWTH-BOSTON-104"), std::string::npos);
		EXPECT_EQ(scene.frame_count(), 117) << "video 174's length";
	}
}

// ---- "wristband" ----

// The band is what a learner can key on: it must carry no skin colour by either rule, be
// there whenever the hand is in full view, sit against the palm, and have the contrast
// SIFT needs; the left hand has none.
TEST(SyntheticScene, WristbandIsNotSkinColouredAndAdjoinsThePalm)
{
	for (const cv::Size size : {cv::Size(640, 480), cv::Size(320, 240)}) {
		const SyntheticScene scene("wristband", size);
		const double area_scale = size.area() / (640.0 * 480.0);
		for (int i = 0; i < scene.frame_count(); i += 3) {
			SCOPED_TRACE("frame " + std::to_string(i) + " at " +
				     std::to_string(size.width));
			cv::Mat bgr, grey;
			SceneTruth truth;
			scene.render(i, bgr, truth);
			const cv::Mat band = scene.band_mask(i);
			ASSERT_EQ(band.size(), size);
			ASSERT_EQ(band.type(), CV_8U);
			const int shown = cv::countNonZero(band);
			EXPECT_EQ(cv::countNonZero(ycrcb_skin_pixels(bgr) & band), 0);
			EXPECT_EQ(cv::countNonZero(skin_pixels(bgr) & band), 0);
			// In full view (not leaving or entering at the bottom): about 29 x 10
			// units.
			const bool in_view = i < 85 || i >= 130;
			if (!in_view) {
				if (!truth.right.visible) {
					EXPECT_EQ(shown, 0);
				}
				continue;
			}
			ASSERT_GT(shown, 220 * area_scale);
			EXPECT_LT(shown, 400 * area_scale);
			// It adjoins the palm: skin of the right hand touches it.
			cv::Mat rim;
			cv::dilate(band, rim, cv::Mat());
			cv::Mat labels;
			cv::connectedComponents(ycrcb_skin_pixels(bgr), labels, 8);
			const int hand = labels.at<int>(cvRound(truth.right.centre.y),
							cvRound(truth.right.centre.x));
			ASSERT_NE(hand, 0);
			EXPECT_GT(cv::countNonZero((labels == hand) & rim), 0);
			// Worn by the right hand only.
			const cv::Rect box = cv::boundingRect(band);
			const cv::Point2d middle(box.x + box.width / 2.0, box.y + box.height / 2.0);
			const double px = size.width / 640.0;
			EXPECT_LT(cv::norm(middle - truth.right.centre), 45.0 * px);
			EXPECT_GT(cv::norm(middle - truth.left.centre), 80.0 * px);
			// High contrast: dark and light squares.
			cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
			cv::Scalar mean, deviation;
			cv::meanStdDev(grey, mean, deviation, band);
			EXPECT_GT(deviation[0], 60.0);
		}
	}
	// No other scene has a band.
	const SyntheticScene basic("basic");
	EXPECT_EQ(cv::countNonZero(basic.band_mask(0)), 0);
}

// What the band is for: SIFT finds keypoints on it at 640x480, more than on the ball.
TEST(SyntheticScene, WristbandGivesSiftKeypoints)
{
	const SyntheticScene scene("wristband");
	const cv::Ptr<cv::SIFT> sift = cv::SIFT::create();
	for (const int i : {30, 75, 150, 180}) {
		cv::Mat bgr, grey, near_band;
		SceneTruth truth;
		scene.render(i, bgr, truth);
		cv::dilate(scene.band_mask(i), near_band, cv::Mat(), {-1, -1}, 2);
		cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
		std::vector<cv::KeyPoint> keypoints;
		sift->detect(grey, keypoints);
		int on_band = 0, on_ball = 0;
		for (const cv::KeyPoint &k : keypoints) {
			on_band += near_band.at<uchar>(cvRound(k.pt.y), cvRound(k.pt.x)) != 0;
			on_ball += cv::norm(cv::Point2d(k.pt) - kWristbandBall) <
				   kWristbandBallRadius + 4.0;
		}
		EXPECT_GE(on_band, 8) << "frame " << i;
		EXPECT_GT(on_band, on_ball) << "frame " << i;
	}
}

// The truth stays the centroid of palm and fingers: the band is not skin and not counted.
TEST(SyntheticScene, WristbandTruthIsTheCentroidOfTheSkinPixels)
{
	for (const cv::Size size : {cv::Size(640, 480), cv::Size(320, 240)}) {
		const SyntheticScene scene("wristband", size);
		for (const int i : {0, 15, 30, 45, 59, 70, 140, 160, 180, 199}) {
			SCOPED_TRACE("frame " + std::to_string(i) + " at " +
				     std::to_string(size.width));
			cv::Mat bgr, labels, stats, centroids;
			SceneTruth truth;
			scene.render(i, bgr, truth);
			ASSERT_TRUE(truth.right.visible);
			cv::connectedComponentsWithStats(skin_pixels(bgr), labels, stats, centroids,
							 8);
			const int label = labels.at<int>(cvRound(truth.right.centre.y),
							 cvRound(truth.right.centre.x));
			ASSERT_NE(label, 0);
			EXPECT_NEAR(centroids.at<double>(label, 0), truth.right.centre.x, 0.05);
			EXPECT_NEAR(centroids.at<double>(label, 1), truth.right.centre.y, 0.05);
			EXPECT_NE(label, labels.at<int>(cvRound(truth.left.centre.y),
							cvRound(truth.left.centre.x)))
				<< "the hands should be apart";
		}
	}
}

// The ball appears at frame 20 and stays put; in frames 60-90 the right hand darts to it,
// rests beside it and goes down past it, close but never one skin blob with it: the ball's
// component is the ball's disc alone, and at least 4 design units of non-skin separate
// it from any other skin.
TEST(SyntheticScene, WristbandBallStaysApartFromTheRightHand)
{
	for (const cv::Size size : {cv::Size(640, 480), cv::Size(320, 240)}) {
		const SyntheticScene scene("wristband", size);
		const double px = size.width / 640.0;
		const cv::Point2d centre = design_to_pixels(kWristbandBall, size);
		const double radius = kWristbandBallRadius * px;
		const cv::Point top_left = design_to_pixels({90.0, 290.0}, size);
		const cv::Point bottom_right = design_to_pixels({270.0, 480.0}, size);
		const cv::Rect roi = cv::Rect(top_left, bottom_right) & cv::Rect(cv::Point(), size);
		const cv::Point ball_in_roi =
			cv::Point(cvRound(centre.x), cvRound(centre.y)) - roi.tl();
		for (const int i : {0, 19}) {
			cv::Mat bgr;
			SceneTruth truth;
			scene.render(i, bgr, truth);
			EXPECT_EQ(ycrcb_skin_pixels(bgr)(roi).at<uchar>(ball_in_roi), 0)
				<< "no ball yet in frame " << i;
		}
		double closest = 1e9;
		for (int i = 60; i <= 90; ++i) {
			SCOPED_TRACE("frame " + std::to_string(i) + " at " +
				     std::to_string(size.width));
			cv::Mat bgr, labels, stats, centroids;
			SceneTruth truth;
			scene.render(i, bgr, truth);
			const cv::Mat skin = ycrcb_skin_pixels(bgr)(roi) | skin_pixels(bgr)(roi);
			cv::connectedComponentsWithStats(skin, labels, stats, centroids, 8);
			const int ball = labels.at<int>(ball_in_roi);
			ASSERT_NE(ball, 0) << "the ball is skin-coloured";
			const cv::Rect ball_box(stats.at<int>(ball, cv::CC_STAT_LEFT),
						stats.at<int>(ball, cv::CC_STAT_TOP),
						stats.at<int>(ball, cv::CC_STAT_WIDTH),
						stats.at<int>(ball, cv::CC_STAT_HEIGHT));
			EXPECT_LE(ball_box.width, 2.0 * radius + 2.0) << "joined to something";
			EXPECT_LE(ball_box.height, 2.0 * radius + 2.0) << "joined to something";
			EXPECT_GT(stats.at<int>(ball, cv::CC_STAT_AREA),
				  0.9 * CV_PI * radius * radius);
			// The right hand is in the ROI, visible, and not the ball.
			ASSERT_TRUE(truth.right.visible);
			const cv::Mat others = (labels != ball) & skin;
			ASSERT_GT(cv::countNonZero(others), 300 * px * px);
			const cv::Point hand = cv::Point(cvRound(truth.right.centre.x),
							 cvRound(truth.right.centre.y)) -
					       roi.tl();
			if (cv::Rect(cv::Point(), roi.size()).contains(hand) &&
			    skin.at<uchar>(hand)) {
				EXPECT_NE(labels.at<int>(hand), ball);
			}
			cv::Mat distance;
			cv::distanceTransform(labels != ball, distance, cv::DIST_L2,
					      cv::DIST_MASK_PRECISE);
			double gap = 0.0;
			cv::minMaxLoc(distance, &gap, nullptr, nullptr, nullptr, others);
			closest = std::min(closest, gap);
			// 4 units of non-skin between pixel centres 5 units apart (at 640x480).
			EXPECT_GE(gap, std::max(2.0, 4.0 * px) + 1.0);
		}
		std::cout << "[ NOTE     ] wristband: closest skin to the ball in frames 60-90: "
			  << closest << " px at " << size.width << "x" << size.height << "\n";
		// Close enough to look touching.
		EXPECT_LT(closest, 12.0 * px);
	}
}

// The right hand darts to the ball (most of the way in 6 frames, then stops dead), leaves
// the frame at the bottom for at least 15 frames while the left stays in view, and
// comes back right of the face.
TEST(SyntheticScene, WristbandRightHandDartsLeavesAndReturnsOnTheFarSide)
{
	for (const cv::Size size : {cv::Size(640, 480), cv::Size(320, 240)}) {
		const SyntheticScene scene("wristband", size);
		SCOPED_TRACE("at " + std::to_string(size.width));
		ASSERT_EQ(scene.frame_count(), 200);
		std::vector<SceneTruth> truths(scene.frame_count());
		for (int i = 0; i < scene.frame_count(); ++i) {
			cv::Mat bgr;
			scene.render(i, bgr, truths[i]);
		}
		const cv::Point2d start = truths[60].right.centre, rest = truths[67].right.centre;
		const double dart = cv::norm(rest - start);
		EXPECT_GT(dart, 60.0 * size.width / 640.0);
		EXPECT_LT(cv::norm(truths[66].right.centre - rest), 0.2 * dart)
			<< "most of the way in 6 frames";
		for (int i = 67; i < 80; ++i)
			EXPECT_EQ(truths[i].right.centre, rest) << "at rest, frame " << i;

		int longest = 0, run = 0, first_hidden = -1;
		for (int i = 0; i < scene.frame_count(); ++i) {
			const SceneTruth &t = truths[i];
			EXPECT_TRUE(t.left.visible) << "frame " << i;
			EXPECT_EQ(t.left.occluded_fraction, 0.0) << "frame " << i;
			EXPECT_EQ(t.right.occluded_fraction, 0.0) << "frame " << i;
			if (!t.right.visible) {
				if (run == 0 && first_hidden < 0)
					first_hidden = i;
				longest = std::max(longest, ++run);
				EXPECT_GT(t.right.centre.y, size.height) << "below, frame " << i;
			} else {
				run = 0;
			}
		}
		EXPECT_GE(longest, 15);
		EXPECT_GE(first_hidden, 85);
		EXPECT_LE(first_hidden, 100);

		const double face_x = design_to_pixels({320.0, 0.0}, size).x;
		for (int i = 140; i < scene.frame_count(); ++i) {
			EXPECT_TRUE(truths[i].right.visible) << "frame " << i;
			EXPECT_GT(truths[i].right.centre.x, face_x) << "frame " << i;
			// Below the face.
			EXPECT_GT(truths[i].right.centre.y,
				  truths[i].face.y + truths[i].face.height)
				<< "frame " << i;
		}
	}
}
