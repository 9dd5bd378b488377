#include "handtrack/sift.hpp"

#include "hand_crops.hpp"
#include "test_data.hpp"

#include <gtest/gtest.h>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <iostream>
#include <vector>

using namespace handtrack;

namespace
{

double angle_difference(double a, double b)
{
	const double d = std::fmod(std::fabs(a - b), 360.0);
	return std::min(d, 360 - d);
}

struct Match {
	int matched = 0, total = 0;
	int same_octave = 0;       // of the matched: octave and layer as cv::SIFT packs them
	double response_error = 0; // the largest relative difference in response
	double descriptor_sum = 0, descriptor_max = 0;
	int far = 0; // of the matched: descriptors more than 5 % of the norm (25.6) apart

	// Adds another image's tally: counts and sums add, worst cases keep the worst.
	void add(const Match &o)
	{
		matched += o.matched;
		total += o.total;
		same_octave += o.same_octave;
		response_error = std::max(response_error, o.response_error);
		descriptor_sum += o.descriptor_sum;
		descriptor_max = std::max(descriptor_max, o.descriptor_max);
		far += o.far;
	}
};

// For each of a's keypoints, one of b's within 0.5 px, 5 % in size and 5 degrees in angle
// (the one with the nearest descriptor).
Match match(const std::vector<cv::KeyPoint> &a, const cv::Mat &da,
	    const std::vector<cv::KeyPoint> &b, const cv::Mat &db)
{
	Match m;
	m.total = int(a.size());
	for (size_t i = 0; i < a.size(); ++i) {
		double best = -1;
		size_t with = 0;
		for (size_t j = 0; j < b.size(); ++j) {
			if (cv::norm(a[i].pt - b[j].pt) > 0.5 ||
			    std::fabs(a[i].size - b[j].size) > 0.05 * a[i].size ||
			    angle_difference(a[i].angle, b[j].angle) > 5)
				continue;
			const double d = cv::norm(da.row(int(i)), db.row(int(j)), cv::NORM_L2);
			if (best < 0 || d < best) {
				best = d;
				with = j;
			}
		}
		if (best >= 0) {
			++m.matched;
			m.same_octave += (a[i].octave & 0xffff) == (b[with].octave & 0xffff);
			m.response_error =
				std::max(m.response_error,
					 double(std::fabs(a[i].response - b[with].response)) /
						 a[i].response);
			m.descriptor_sum += best;
			m.descriptor_max = std::max(m.descriptor_max, best);
			m.far += best > 0.05 * 512;
		}
	}
	return m;
}

// The thesis preset's regions (learning.max_region 0) reach the whole processing frame:
// every eval clip's frame 5 at 320x240, which also takes the later octaves.
TEST(Sift, MatchesOpenCvOnWholeFrames)
{
	std::vector<cv::Mat> frames;
	test::for_eval_frames({5}, [&](const std::string &, int, const cv::Mat &bgr) {
		cv::Mat grey, small;
		cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
		cv::resize(grey, small, cv::Size(320, 240), 0, 0, cv::INTER_AREA);
		frames.push_back(small);
	});
	if (frames.empty())
		GTEST_SKIP() << "no eval clips (HANDTRACK_DATA)";
	handtrack::test::OneThread one;
	cv::Ptr<cv::SIFT> reference = cv::SIFT::create(0, 3, 0.04);
	Sift ours(SiftParams{}, cv::Size(320, 240));
	Match a_total, b_total;
	long dropped = 0;
	for (const cv::Mat &frame : frames) {
		std::vector<cv::KeyPoint> want, got;
		cv::Mat dw, dg;
		reference->detectAndCompute(frame, cv::noArray(), want, dw);
		ours.detect_and_compute(frame, got, dg);
		dropped += ours.dropped();
		const Match a = match(want, dw, got, dg), b = match(got, dg, want, dw);
		a_total.add(a);
		b_total.add(b);
	}
	// Measured here: 1746 of 1746 both ways, descriptor distance mean 0.19 and max 19.4.
	EXPECT_GE(a_total.matched, 0.995 * a_total.total);
	EXPECT_GE(b_total.matched, 0.995 * b_total.total);
	EXPECT_LT(a_total.descriptor_sum / std::max(1, a_total.matched), 1.0);
	// On x86-64 no pair is 5 % apart (max 19.4); on AArch64, where cv::SIFT is built
	// for NEON and rounds otherwise, 1 of 1768 is (26.3): at most one in 500, none past 20 %.
	EXPECT_LE(a_total.far, a_total.matched / 500);
	EXPECT_LT(a_total.descriptor_max, 0.2 * 512);
	EXPECT_EQ(dropped, 0);
	EXPECT_EQ(a_total.same_octave, a_total.matched);
	EXPECT_LT(a_total.response_error, 1e-4);
	std::cout << frames.size() << " frames: " << a_total.matched << " of " << a_total.total
		  << " OpenCV keypoints matched, " << b_total.matched << " of " << b_total.total
		  << " of ours; descriptor distance mean "
		  << a_total.descriptor_sum / std::max(1, a_total.matched) << " max "
		  << a_total.descriptor_max << ", " << a_total.far
		  << " past 5 %; same octave and layer " << a_total.same_octave
		  << ", response within " << a_total.response_error << "\n";
}

TEST(Sift, MatchesOpenCvOnHandRegions)
{
	const std::vector<cv::Mat> crops = test::hand_crops();
	if (crops.empty())
		GTEST_SKIP() << "no eval clips (HANDTRACK_DATA)";
	handtrack::test::OneThread one;
	cv::Ptr<cv::SIFT> reference = cv::SIFT::create(0, 3, 0.04);
	Sift ours(SiftParams{}, cv::Size(160, 160));
	Match theirs_in_ours, ours_in_theirs;
	int most = 0, in_order = 0;
	long dropped = 0;
	double worst_area = 0;
	for (const cv::Mat &crop : crops) {
		std::vector<cv::KeyPoint> want, got;
		cv::Mat dw, dg;
		reference->detectAndCompute(crop, cv::noArray(), want, dw);
		const int n = ours.detect_and_compute(crop, got, dg);
		ASSERT_EQ(n, int(got.size()));
		ASSERT_EQ(dg.rows, int(got.size()));
		most = std::max(most, int(got.size()));
		dropped += ours.dropped();
		worst_area = std::max(worst_area, double(got.size()) / crop.total());
		const Match a = match(want, dw, got, dg), b = match(got, dg, want, dw);
		bool same_order = want.size() == got.size();
		for (size_t i = 0; same_order && i < want.size(); ++i)
			same_order = cv::norm(want[i].pt - got[i].pt) < 0.01 &&
				     angle_difference(want[i].angle, got[i].angle) < 1;
		in_order += same_order;
		theirs_in_ours.add(a);
		ours_in_theirs.add(b);
	}
	// Measured here: 2270 of 2271 and 2270 of 2270 matched, descriptor distance mean 0.22
	// and max 13.5 (of a norm of 512), at most 239 keypoints (0.0093 a pixel), 42 of the
	// 43 crops' keypoint lists in the same order (the other misses one keypoint). Angles
	// differ by up to about 1 degree: cv::SIFT's gradient angles come from
	// cv::fastAtan2 (about 0.3 degrees off), which moves samples across histogram bins.
	EXPECT_GE(theirs_in_ours.matched, 0.995 * theirs_in_ours.total);
	EXPECT_GE(ours_in_theirs.matched, 0.995 * ours_in_theirs.total);
	EXPECT_LT(theirs_in_ours.descriptor_sum / std::max(1, theirs_in_ours.matched), 1.0);
	// On x86-64 no pair is 5 % apart; on AArch64 (cv::SIFT on NEON) one of 2264 is, at 48.3.
	EXPECT_LE(theirs_in_ours.far, theirs_in_ours.matched / 500);
	EXPECT_LT(theirs_in_ours.descriptor_max, 0.2 * 512);
	EXPECT_LT(worst_area, 0.02);
	EXPECT_EQ(dropped, 0);
	EXPECT_GE(in_order, int(crops.size()) - 2);
	// Octave and layer as cv::SIFT packs them, response within 1.3e-5 of its (relative).
	EXPECT_EQ(theirs_in_ours.same_octave, theirs_in_ours.matched);
	EXPECT_LT(theirs_in_ours.response_error, 1e-4);
	std::cout << crops.size() << " crops: " << theirs_in_ours.matched << " of "
		  << theirs_in_ours.total << " OpenCV keypoints matched, " << ours_in_theirs.matched
		  << " of " << ours_in_theirs.total << " of ours; descriptor distance mean "
		  << theirs_in_ours.descriptor_sum / std::max(1, theirs_in_ours.matched) << " max "
		  << theirs_in_ours.descriptor_max << ", " << theirs_in_ours.far
		  << " past 5 %; most keypoints " << most << ", per pixel " << worst_area
		  << "; same octave and layer " << theirs_in_ours.same_octave
		  << ", response within " << theirs_in_ours.response_error << "; " << in_order
		  << " crops in OpenCV's order throughout\n";
}

} // namespace

namespace
{

// A flat background with Gaussian blobs (sigma, amplitude, centre), sampled at pixel
// centres (the pixel at column x, row y is the point (x, y)).
struct Blob {
	double sigma, amplitude, x, y;
};
cv::Mat blobs(cv::Size size, const std::vector<Blob> &list, double background = 40)
{
	cv::Mat out(size, CV_8UC1);
	for (int y = 0; y < size.height; ++y)
		for (int x = 0; x < size.width; ++x) {
			double v = background;
			for (const Blob &b : list)
				v += b.amplitude *
				     std::exp(-((x - b.x) * (x - b.x) + (y - b.y) * (y - b.y)) /
					      (2 * b.sigma * b.sigma));
			out.at<std::uint8_t>(y, x) = cv::saturate_cast<std::uint8_t>(v);
		}
	return out;
}

// Where a blob's keypoint should be (Lowe 2004 section 3). SIFT takes the input to carry a
// blur of 0.5, so at a keypoint sigma t (input pixels) a blob of sigma s has been blurred to
// a variance a + t^2, a = s^2 - 1/4, and its centre value is proportional to 1 / (a + t^2).
// The difference of Gaussians D(t) = L(k t) - L(t) (k = 2^(1/3); the keypoint's sigma is the
// lower image's) is then proportional to t^2 / ((a + t^2) (a + k^2 t^2)), extreme at
// t^2 = a / k. The doubling's bilinear taps (3/4 and 1/4, half an input pixel apart) add
// 3/64 px^2 to a. A keypoint's size is 2 t. Positions are reported as cv::SIFT reports them:
// doubled pixel X lies at input X / 2 - 1/4 but is reported as X / 2, a quarter pixel right
// of (and below) the true point.
TEST(Sift, AGaussianBlobGivesKeypointsAtItsCentreAndScale)
{
	for (const double s : {3.0, 4.0, 6.0}) {
		const double cx = 47.3, cy = 48.6;
		const cv::Mat img = blobs({96, 96}, {{s, 150, cx, cy}});
		Sift ours(SiftParams{}, img.size());
		std::vector<cv::KeyPoint> kps;
		cv::Mat d;
		ASSERT_GE(ours.detect_and_compute(img, kps, d), 1) << "sigma " << s;
		const double size = 2 * std::sqrt((s * s - 0.25 + 3.0 / 64) / std::cbrt(2.0));
		for (const cv::KeyPoint &k : kps) {
			EXPECT_NEAR(k.pt.x, cx + 0.25, 0.1) << "sigma " << s;
			EXPECT_NEAR(k.pt.y, cy + 0.25, 0.1) << "sigma " << s;
			EXPECT_NEAR(k.size, size, 0.01 * size) << "sigma " << s;
			EXPECT_GT(k.response, 0.04 / 3);
		}
	}
}

// A quarter turn of the image (exact: pixels move, none is interpolated) turns each keypoint
// of the doubled octave by 90 degrees about the rotated position and leaves its descriptor
// (relative to its angle) as it was; later octaves subsample even pixels, which a turn of an
// even-sized image maps onto odd ones, so they move slightly.
TEST(Sift, AQuarterTurnTurnsTheKeypointsAndKeepsTheirDescriptors)
{
	const cv::Mat img = blobs({84, 80}, {{1.6, 150, 40.2, 41.3}, {1.2, -60, 42.6, 40.1}});
	cv::Mat turned;
	cv::rotate(img, turned, cv::ROTATE_90_CLOCKWISE);
	Sift ours(SiftParams{}, cv::Size(96, 96));
	std::vector<cv::KeyPoint> a, b;
	cv::Mat da, db;
	ours.detect_and_compute(img, a, da);
	da = da.clone();
	ours.detect_and_compute(turned, b, db);
	int checked = 0;
	for (size_t i = 0; i < a.size(); ++i) {
		if ((a[i].octave & 255) != 255)
			continue;
		++checked;
		// Column x, row y goes to column rows - 1 - y, row x; reported points are a
		// quarter pixel off the true ones.
		const cv::Point2f want(float(img.rows) - 0.5f - a[i].pt.y, a[i].pt.x);
		int found = -1;
		for (size_t j = 0; j < b.size(); ++j)
			if (cv::norm(b[j].pt - want) < 0.01 &&
			    angle_difference(b[j].angle, a[i].angle + 90) < 0.1)
				found = int(j);
		ASSERT_GE(found, 0) << "keypoint at " << a[i].pt << " angle " << a[i].angle;
		EXPECT_NEAR(b[size_t(found)].size, a[i].size, 1e-4 * a[i].size);
		EXPECT_LE(cv::norm(da.row(int(i)), db.row(found), cv::NORM_INF), 1.0);
	}
	EXPECT_GE(checked, 1);
}

// cv::KeyPointsFilter::removeDuplicatedSorted's order: x, y, then the larger size first.
TEST(Sift, KeypointsComeInOpenCvsOrder)
{
	cv::Mat noise(160, 160, CV_8UC1), img;
	cv::RNG(7).fill(noise, cv::RNG::UNIFORM, 0, 256);
	cv::GaussianBlur(noise, img, cv::Size(), 2.0);
	cv::normalize(img, img, 0, 255, cv::NORM_MINMAX);
	Sift ours(SiftParams{}, cv::Size(160, 160));
	std::vector<cv::KeyPoint> kps;
	cv::Mat d;
	ASSERT_GE(ours.detect_and_compute(img, kps, d), 100);
	for (size_t i = 1; i < kps.size(); ++i) {
		const cv::KeyPoint &p = kps[i - 1], &q = kps[i];
		const bool ordered = p.pt.x < q.pt.x || (p.pt.x == q.pt.x && p.pt.y < q.pt.y) ||
				     (p.pt == q.pt && p.size > q.size) ||
				     (p.pt == q.pt && p.size == q.size && p.angle < q.angle);
		EXPECT_TRUE(ordered) << i;
	}
}

// Over capacity, the strongest are kept (with their own descriptors); so with max_features.
TEST(Sift, KeepsTheStrongestOverCapacityAndMaxFeatures)
{
	const cv::Mat img = blobs({128, 128}, {{2, 120, 30, 30},
					       {3, 90, 80, 50},
					       {1.5, -50, 40, 90},
					       {4, 70, 90, 100},
					       {2.5, -80, 100, 30}});
	Sift all(SiftParams{}, img.size());
	std::vector<cv::KeyPoint> every;
	cv::Mat de;
	const int n = all.detect_and_compute(img, every, de);
	ASSERT_GE(n, 12);
	de = de.clone();
	std::vector<float> responses;
	for (const cv::KeyPoint &k : every)
		responses.push_back(k.response);
	std::sort(responses.rbegin(), responses.rend());

	for (const bool by_capacity : {true, false}) {
		SiftParams p;
		(by_capacity ? p.max_keypoints : p.max_features) = 10;
		Sift few(p, img.size());
		std::vector<cv::KeyPoint> kept;
		cv::Mat dk;
		const int m = few.detect_and_compute(img, kept, dk);
		// max_features keeps ties with the tenth, as cv::KeyPointsFilter::retainBest.
		int ties = 0;
		for (int i = 10; i < n; ++i)
			ties += responses[size_t(i)] == responses[9];
		EXPECT_EQ(m, by_capacity ? 10 : 10 + ties);
		EXPECT_EQ(few.dropped(), by_capacity ? n - 10 : 0);
		for (int i = 0; i < m; ++i) {
			EXPECT_GE(kept[size_t(i)].response, responses[9]);
			int same = -1;
			for (int j = 0; j < n; ++j)
				if (every[size_t(j)].pt == kept[size_t(i)].pt &&
				    every[size_t(j)].angle == kept[size_t(i)].angle)
					same = j;
			ASSERT_GE(same, 0);
			EXPECT_EQ(cv::norm(dk.row(i), de.row(same), cv::NORM_INF), 0.0);
		}
	}
}

} // namespace

namespace
{

// Images too small for an extremum 5 px from the edge of the doubled octave, thin ones, and
// an object sized for tiny images (its blur ring is taller than its planes).
TEST(Sift, SmallAndThinImages)
{
	Sift large(SiftParams{}, cv::Size(200, 200));
	Sift tiny(SiftParams{}, cv::Size(8, 8));
	std::vector<cv::KeyPoint> kps;
	cv::Mat d;
	for (const cv::Size size :
	     {cv::Size(1, 1), cv::Size(3, 7), cv::Size(5, 5), cv::Size(8, 8)}) {
		const cv::Mat img = blobs(size, {{1.0, 100, size.width / 2.0, size.height / 2.0}});
		EXPECT_EQ(large.detect_and_compute(img, kps, d), 0) << size;
		EXPECT_EQ(tiny.detect_and_compute(img, kps, d), 0) << size;
		EXPECT_EQ(d.rows, 0);
	}
	EXPECT_EQ(large.detect_and_compute(cv::Mat(), kps, d), 0);
	EXPECT_EQ(tiny.detect_and_compute(cv::Mat(3, 3, CV_8UC3), kps, d), -1);
	// A strip 6 px high, 200 wide: blobs along it still give keypoints (the doubled octave
	// is 12 high, enough for the 5 px border), each matched by cv::SIFT's.
	const cv::Mat strip = blobs({200, 6}, {{1.2, 150, 50.3, 2.6}, {1.0, -80, 120.6, 3.1}});
	std::vector<cv::KeyPoint> want;
	cv::Mat dw;
	cv::SIFT::create(0, 3, 0.04)->detectAndCompute(strip, cv::noArray(), want, dw);
	const int n = large.detect_and_compute(strip, kps, d);
	EXPECT_GE(n, 1);
	EXPECT_EQ(n, int(want.size()));
	EXPECT_EQ(match(want, dw, kps, d).matched, int(want.size()));
}

} // namespace
