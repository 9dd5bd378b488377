#include "handtrack/haar_cascade.hpp"

#include "test_data.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>
#include <opencv2/objdetect.hpp>

#include <algorithm>
#include <iostream>
#include <random>
#include <string>
#include <tuple>
#include <vector>

using namespace handtrack;

namespace
{

const std::string cascade_path =
	"/usr/share/opencv4/haarcascades/haarcascade_frontalface_default.xml";

struct Search {
	cv::Size min_size, max_size;
	cv::Rect roi; // empty: the whole image
};

std::string describe(const cv::Size &image, const Search &s)
{
	return "image " + std::to_string(image.width) + "x" + std::to_string(image.height) +
	       " min " + std::to_string(s.min_size.width) + " max " +
	       std::to_string(s.max_size.width) + " roi " + std::to_string(s.roi.x) + "," +
	       std::to_string(s.roi.y) + " " + std::to_string(s.roi.width) + "x" +
	       std::to_string(s.roi.height);
}

// Both detectors on one image; the rectangles in OpenCV's order. Returns how many.
int expect_same(cv::CascadeClassifier &reference, HaarCascade &ours, const cv::Mat &grey,
		const Search &s, const std::string &where)
{
	const cv::Mat view = s.roi.empty() ? grey : grey(s.roi);
	std::vector<cv::Rect> want, got;
	reference.detectMultiScale(view, want, 1.1, 3, 0, s.min_size, s.max_size);
	ours.detect(view, got, 1.1, 3, s.min_size, s.max_size);
	EXPECT_EQ(got, want) << where << " " << describe(grey.size(), s);
	return int(want.size());
}

} // namespace

TEST(HaarCascade, LoadsTheFaceCascade)
{
	HaarCascade c;
	std::string error;
	ASSERT_TRUE(c.load(cascade_path, &error)) << error;
	EXPECT_EQ(c.window(), cv::Size(24, 24));
	EXPECT_FALSE(c.load("/nonexistent.xml", &error));
	EXPECT_TRUE(c.empty());
	EXPECT_FALSE(error.empty());
}

// cv::resize with INTER_LINEAR_EXACT, which detectMultiScale uses for each scale, bit for
// bit: random images and sizes both ways, views, and the exact half that OpenCV hands to
// INTER_AREA. vector: the horizontal pass in this build's vector kernel.
static void expect_linear_exact_resize_equals_opencvs(bool vector)
{
	std::mt19937 rng(7);
	std::uniform_int_distribution<int> side(1, 200);
	cv::Mat big(260, 260, CV_8U);
	cv::randu(big, 0, 256);
	std::vector<std::uint8_t> dst;
	std::vector<std::uint16_t> rows;
	std::vector<int> xo, xc;
	int compared = 0;
	for (int trial = 0; trial < 600; ++trial) {
		const int sw = side(rng), sh = side(rng);
		cv::Size d(side(rng), side(rng));
		if (trial % 5 == 0) // the cascade's kind: a factor of 1.1^k both ways
			d = cv::Size(std::max(1, cvRound(sw / std::pow(1.1f, float(trial % 17)))),
				     std::max(1, cvRound(sh / std::pow(1.1f, float(trial % 17)))));
		if (trial % 50 == 1)
			d = cv::Size(std::max(1, sw / 2), std::max(1, sh / 2));
		// Views, and every third image on its own, where a row's last pixels end its
		// buffer: the vector pass must not read past them.
		const cv::Mat view = big(cv::Rect(trial % 37, trial % 23, sw, sh));
		const cv::Mat src = trial % 3 == 0 ? view.clone() : view;
		cv::Mat want;
		cv::resize(src, want, d, 0, 0, cv::INTER_LINEAR_EXACT);
		dst.assign(std::size_t(d.area()), 0);
		rows.assign(std::size_t(2 * d.width), 0);
		xo.assign(std::size_t(d.width), 0);
		xc.assign(std::size_t(d.width), 0);
		linear_exact_resize(src, d, dst.data(), rows.data(), xo.data(), xc.data(), vector);
		const cv::Mat got(d, CV_8U, dst.data());
		ASSERT_EQ(cv::countNonZero(got != want), 0)
			<< sw << "x" << sh << " -> " << d.width << "x" << d.height;
		++compared;
	}
	// Even sizes halved exactly.
	for (int w = 2; w <= 120; w += 2) {
		const cv::Mat src = big(cv::Rect(3, 5, w, w + 2));
		const cv::Size d(w / 2, w / 2 + 1);
		cv::Mat want;
		cv::resize(src, want, d, 0, 0, cv::INTER_LINEAR_EXACT);
		dst.assign(std::size_t(d.area()), 0);
		rows.assign(std::size_t(2 * d.width), 0);
		xo.assign(std::size_t(d.width), 0);
		xc.assign(std::size_t(d.width), 0);
		linear_exact_resize(src, d, dst.data(), rows.data(), xo.data(), xc.data(), vector);
		ASSERT_EQ(cv::countNonZero(cv::Mat(d, CV_8U, dst.data()) != want), 0) << w;
		++compared;
	}
	EXPECT_EQ(compared, 660);
}

TEST(HaarCascade, LinearExactResizeEqualsOpenCvs)
{
	expect_linear_exact_resize_equals_opencvs(false);
}

TEST(HaarCascade, LinearExactResizeInVectorsEqualsOpenCvs)
{
	if (!HaarCascade::simd_available())
		GTEST_SKIP() << "no vector kernels in this build or on this CPU";
	expect_linear_exact_resize_equals_opencvs(true);
}

// Synthetic images: noise (deep in the cascade nowhere), flat (the variance gate), a
// gradient, the smallest sizes, and min/max sizes that no scale fits (OpenCV then takes
// the scale nearest min_size).
TEST(HaarCascade, EqualsOpenCvOnSyntheticImages)
{
	cv::CascadeClassifier reference(cascade_path);
	ASSERT_FALSE(reference.empty());
	HaarCascade ours;
	ASSERT_TRUE(ours.load(cascade_path));
	test::OneThread one;
	std::mt19937 rng(3);
	std::vector<cv::Mat> images;
	cv::Mat noise(240, 320, CV_8U);
	cv::randu(noise, 0, 256);
	images.push_back(noise);
	images.emplace_back(240, 320, CV_8U, cv::Scalar(128));
	cv::Mat ramp(120, 160, CV_8U);
	for (int y = 0; y < ramp.rows; ++y)
		for (int x = 0; x < ramp.cols; ++x)
			ramp.at<uchar>(y, x) = uchar((x * 3 + y * 5 + (x * y) % 17) & 255);
	images.push_back(ramp);
	cv::Mat blobs(200, 200, CV_8U, cv::Scalar(90));
	for (int i = 0; i < 40; ++i)
		cv::circle(blobs, cv::Point(int(rng() % 200), int(rng() % 200)),
			   int(rng() % 30 + 2), cv::Scalar(double(rng() % 256)), cv::FILLED);
	images.push_back(blobs);
	images.push_back(noise(cv::Rect(0, 0, 24, 24)));
	images.push_back(noise(cv::Rect(5, 7, 31, 26)));
	images.push_back(noise(cv::Rect(0, 0, 23, 40))); // narrower than the window
	const std::vector<Search> searches = {
		{},
		{{40, 40}, {40, 40}, {}}, // between two scales
		{{0, 0}, {20, 20}, {}},   // below the window
		{{30, 30}, {60, 60}, {}},
		{{300, 300}, {0, 0}, {}}, // larger than the image
	};
	int runs = 0;
	for (const cv::Mat &img : images)
		for (const Search &s : searches) {
			expect_same(reference, ours, img, s, "synthetic");
			++runs;
		}
	EXPECT_EQ(runs, 35);
}

// Real frames: every eval clip, up to 16 frames each (the short clips give fewer), in grey at the
// default preset's 320x240 and (a third of them) at 640x480; whole images, the default preset's min
// size, min/max bounds like the local search's, and views around the middle. OpenCV at one thread,
// so the order is compared too.
TEST(HaarCascade, EqualsOpenCvOnRealFrames)
{
	cv::CascadeClassifier reference(cascade_path);
	ASSERT_FALSE(reference.empty());
	HaarCascade ours;
	ASSERT_TRUE(ours.load(cascade_path));
	test::OneThread one;
	int frames = 0, runs = 0, faces = 0;
	// Under emulation (5 to 70 times slower), two frames a clip.
	const std::vector<int> wanted =
		test::emulated() ? std::vector<int>{0, 50}
				 : std::vector<int>{0,  7,  14, 21,  28,  35,  42,  49,
						    56, 70, 84, 100, 125, 150, 200, 250};
	test::for_eval_frames(wanted, [&](const std::string &clip, int index, const cv::Mat &bgr) {
		cv::Mat grey;
		cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
		for (const cv::Size size : {cv::Size(320, 240), cv::Size(640, 480)}) {
			cv::Mat g;
			cv::resize(grey, g, size, 0, 0, cv::INTER_AREA);
			const std::string where = clip + " frame " + std::to_string(index);
			const int k = size.width / 320;
			std::vector<Search> searches = {
				{},
				{{24 * k, 24 * k}, {}, {}},
				{{30 * k, 30 * k}, {90 * k, 90 * k}, {}},
				{{36 * k, 36 * k},
				 {70 * k, 70 * k},
				 cv::Rect(60 * k, 10 * k, 180 * k, 150 * k)},
				{{}, {}, cv::Rect(17 * k + 1, 3 * k, 201 * k, 133 * k + 1)},
			};
			// The large size costs most: a third of the frames, three searches.
			if (k == 2 && frames % 3 != 0)
				continue;
			if (k == 2)
				searches.resize(3);
			for (const Search &s : searches) {
				faces += expect_same(reference, ours, g, s, where);
				++runs;
			}
		}
		++frames;
	});
	if (frames == 0)
		GTEST_SKIP() << "no eval clips under " << test::data_dir();
	EXPECT_GT(faces, 0);
	std::cout << frames << " frames, " << runs << " searches, " << faces << " faces\n";
}

// Views cut just below a face, so that its windows are the last rows of windows: OpenCV's
// stripes may end before the last row, which it then never scans. Ungrouped too (0
// neighbours: every candidate, clipped).
TEST(HaarCascade, EqualsOpenCvWithTheFaceOnTheLastRows)
{
	cv::CascadeClassifier reference(cascade_path);
	ASSERT_FALSE(reference.empty());
	HaarCascade ours;
	ASSERT_TRUE(ours.load(cascade_path));
	test::OneThread one;
	int views = 0;
	test::for_eval_frames({5, 45}, [&](const std::string &clip, int index, const cv::Mat &bgr) {
		cv::Mat grey, g;
		cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
		cv::resize(grey, g, cv::Size(320, 240), 0, 0, cv::INTER_AREA);
		std::vector<cv::Rect> faces;
		reference.detectMultiScale(g, faces, 1.1, 3, 0, cv::Size(24, 24), cv::Size());
		for (const cv::Rect &f : faces)
			for (int d = -2; d <= 3; ++d) {
				const int bottom = std::min(g.rows, f.y + f.height + d);
				const cv::Mat view = g(cv::Rect(0, 0, g.cols, bottom));
				for (int neighbours : {0, 3}) {
					std::vector<cv::Rect> want, got;
					reference.detectMultiScale(view, want, 1.1, neighbours, 0,
								   cv::Size(24, 24), cv::Size());
					ours.detect(view, got, 1.1, neighbours, cv::Size(24, 24));
					EXPECT_EQ(got, want)
						<< clip << " frame " << index << " rows " << bottom
						<< " neighbours " << neighbours;
				}
				++views;
			}
	});
	if (views == 0)
		GTEST_SKIP() << "no eval clips under " << test::data_dir();
	std::cout << views << " views\n";
}

// With OpenCV's threads on, its candidates come in an order that varies, and so does the
// order of its groups: the same set.
TEST(HaarCascade, EqualsOpenCvsSetWithThreads)
{
	cv::CascadeClassifier reference(cascade_path);
	ASSERT_FALSE(reference.empty());
	HaarCascade ours;
	ASSERT_TRUE(ours.load(cascade_path));
	int frames = 0;
	auto key = [](const cv::Rect &r) { return std::tie(r.x, r.y, r.width, r.height); };
	auto less = [&](const cv::Rect &a, const cv::Rect &b) { return key(a) < key(b); };
	test::for_eval_frames({10, 110}, [&](const std::string &clip, int index,
					     const cv::Mat &bgr) {
		cv::Mat grey, g;
		cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
		cv::resize(grey, g, cv::Size(320, 240), 0, 0, cv::INTER_AREA);
		std::vector<cv::Rect> want, got;
		reference.detectMultiScale(g, want, 1.1, 3, 0, cv::Size(24, 24), cv::Size());
		ours.detect(g, got, 1.1, 3, cv::Size(24, 24), cv::Size());
		std::sort(want.begin(), want.end(), less);
		std::sort(got.begin(), got.end(), less);
		EXPECT_EQ(got, want) << clip << " frame " << index;
		++frames;
	});
	if (frames == 0)
		GTEST_SKIP() << "no eval clips under " << test::data_dir();
}

// Shared among a RowPool's bands (two and three), each band taking the next scale not yet
// taken, the scales give the one-thread rectangles in the one-thread order.
TEST(HaarCascade, RowPoolBandsGiveTheSameRectanglesInOrder)
{
	cv::CascadeClassifier reference(cascade_path);
	ASSERT_FALSE(reference.empty());
	HaarCascade ours;
	ASSERT_TRUE(ours.load(cascade_path));
	test::OneThread one;
	RowPool two(2), three(3);
	int frames = 0;
	test::for_eval_frames({10, 60}, [&](const std::string &clip, int index,
					    const cv::Mat &bgr) {
		cv::Mat grey, g;
		cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
		cv::resize(grey, g, cv::Size(320, 240), 0, 0, cv::INTER_AREA);
		std::vector<cv::Rect> want, got;
		reference.detectMultiScale(g, want, 1.1, 3, 0, cv::Size(19, 19), cv::Size());
		for (RowPool *pool : {&two, &three}) {
			ours.detect(g, got, 1.1, 3, cv::Size(19, 19), cv::Size(), pool);
			EXPECT_EQ(got, want) << clip << " frame " << index << ", "
					     << pool->threads() << " bands";
		}
		const cv::Rect roi(40, 0, 200, 160);
		reference.detectMultiScale(g(roi), want, 1.1, 3, 0, cv::Size(30, 30),
					   cv::Size(80, 80));
		ours.detect(g(roi), got, 1.1, 3, cv::Size(30, 30), cv::Size(80, 80), &two);
		EXPECT_EQ(got, want) << clip << " frame " << index << " in a view";
		++frames;
	});
	if (frames == 0)
		GTEST_SKIP() << "no eval clips under " << test::data_dir();
}

// The AVX2 stumps (when this CPU has them; the other tests run them) and the scalar loop
// give OpenCV's rectangles alike.
TEST(HaarCascade, ScalarStumpsGiveTheSameRectangles)
{
	if (!HaarCascade::simd_available())
		GTEST_SKIP() << "no AVX2 here: only the scalar stumps run";
	cv::CascadeClassifier reference(cascade_path);
	ASSERT_FALSE(reference.empty());
	HaarCascade scalar, vector;
	ASSERT_TRUE(scalar.load(cascade_path));
	ASSERT_TRUE(vector.load(cascade_path));
	scalar.use_simd(false);
	test::OneThread one;
	int frames = 0;
	test::for_eval_frames({15, 65}, [&](const std::string &clip, int index,
					    const cv::Mat &bgr) {
		cv::Mat grey, g;
		cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
		cv::resize(grey, g, cv::Size(320, 240), 0, 0, cv::INTER_AREA);
		for (const Search &s :
		     {Search{}, Search{{30, 30}, {90, 90}, cv::Rect(50, 0, 220, 180)}})
			expect_same(reference, scalar, g, s,
				    clip + " frame " + std::to_string(index));
		// Ungrouped (no neighbours asked for), every window that passes every
		// stage comes out, in scan order: the vector gate, integral rows and
		// stages decide each window as the scalar loop does. The view's rows
		// are strided, and the smallest window puts scales past a factor of 2
		// (step 1) in the list as well.
		for (const cv::Rect &roi : {cv::Rect(0, 0, 320, 240), cv::Rect(37, 11, 201, 163)}) {
			std::vector<cv::Rect> a, b;
			scalar.detect(g(roi), a, 1.1, 0, cv::Size(24, 24));
			vector.detect(g(roi), b, 1.1, 0, cv::Size(24, 24));
			EXPECT_EQ(a, b) << clip << " frame " << index << ", " << roi;
			EXPECT_FALSE(a.empty()) << clip << " frame " << index;
		}
		++frames;
	});
	if (frames == 0)
		GTEST_SKIP() << "no eval clips under " << test::data_dir();
}

// A smaller image after a larger one, and the same again, leave the scratch as it was
// (bench/allocations counts the face stage's allocations, 0 a frame with these kernels).
TEST(HaarCascade, SecondCallKeepsItsResults)
{
	HaarCascade ours;
	ASSERT_TRUE(ours.load(cascade_path));
	cv::Mat noise(240, 320, CV_8U);
	cv::randu(noise, 0, 256);
	std::vector<cv::Rect> a, b, c;
	ours.detect(noise, a, 1.1, 3);
	ours.detect(noise(cv::Rect(10, 10, 100, 90)), b, 1.1, 3);
	ours.detect(noise, c, 1.1, 3);
	EXPECT_EQ(a, c);
}
