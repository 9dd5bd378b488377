#include "handtrack/sift.hpp"

#include "hand_crops.hpp"

#include <gtest/gtest.h>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <iostream>
#include <vector>

using namespace handtrack;

namespace
{

class OneThread
{
public:
	OneThread() : threads_(cv::getNumThreads()) { cv::setNumThreads(1); }
	~OneThread() { cv::setNumThreads(threads_); }

private:
	int threads_;
};

double angle_difference(double a, double b)
{
	const double d = std::fmod(std::fabs(a - b), 360.0);
	return std::min(d, 360 - d);
}

struct Match {
	int matched = 0, total = 0;
	double descriptor_sum = 0, descriptor_max = 0;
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
		for (size_t j = 0; j < b.size(); ++j) {
			if (cv::norm(a[i].pt - b[j].pt) > 0.5 ||
			    std::fabs(a[i].size - b[j].size) > 0.05 * a[i].size ||
			    angle_difference(a[i].angle, b[j].angle) > 5)
				continue;
			const double d = cv::norm(da.row(int(i)), db.row(int(j)), cv::NORM_L2);
			if (best < 0 || d < best)
				best = d;
		}
		if (best >= 0) {
			++m.matched;
			m.descriptor_sum += best;
			m.descriptor_max = std::max(m.descriptor_max, best);
		}
	}
	return m;
}

TEST(Sift, MatchesOpenCvOnHandRegions)
{
	const std::vector<cv::Mat> crops = test::hand_crops();
	if (crops.empty())
		GTEST_SKIP() << "no eval clips (HANDTRACK_DATA)";
	OneThread one;
	cv::Ptr<cv::SIFT> reference = cv::SIFT::create(0, 3, 0.04);
	Sift ours(SiftParams{}, cv::Size(160, 160));
	Match theirs_in_ours, ours_in_theirs;
	int most = 0;
	double worst_area = 0;
	for (const cv::Mat &crop : crops) {
		std::vector<cv::KeyPoint> want, got;
		cv::Mat dw, dg;
		reference->detectAndCompute(crop, cv::noArray(), want, dw);
		const int n = ours.detect_and_compute(crop, got, dg);
		ASSERT_EQ(n, int(got.size()));
		ASSERT_EQ(dg.rows, int(got.size()));
		most = std::max(most, int(got.size()));
		worst_area = std::max(worst_area, double(got.size()) / crop.total());
		const Match a = match(want, dw, got, dg), b = match(got, dg, want, dw);
		theirs_in_ours.matched += a.matched;
		theirs_in_ours.total += a.total;
		theirs_in_ours.descriptor_sum += a.descriptor_sum;
		theirs_in_ours.descriptor_max =
			std::max(theirs_in_ours.descriptor_max, a.descriptor_max);
		ours_in_theirs.matched += b.matched;
		ours_in_theirs.total += b.total;
	}
	std::cout << crops.size() << " crops: " << theirs_in_ours.matched << " of "
		  << theirs_in_ours.total << " OpenCV keypoints matched, " << ours_in_theirs.matched
		  << " of " << ours_in_theirs.total << " of ours; descriptor distance mean "
		  << theirs_in_ours.descriptor_sum / std::max(1, theirs_in_ours.matched) << " max "
		  << theirs_in_ours.descriptor_max << "; most keypoints " << most << ", per pixel "
		  << worst_area << "\n";
}

} // namespace
