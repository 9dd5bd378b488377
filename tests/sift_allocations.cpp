// Sift's heap traffic: none after construction (but the first call's reserve of a keypoint
// vector), counted by bench/heap_counter.cpp, which replaces malloc for the whole program; so
// this is its own test program (handtrack_sift_alloc_test), not part of handtrack_tests.
#include "handtrack/sift.hpp"

#include "heap_counter.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <vector>

using namespace handtrack;

namespace
{

long long allocations()
{
	return handtrack_heap_counts()->allocations.load();
}

// Smoothed noise: a texture with keypoints at every scale SIFT looks at.
cv::Mat texture(cv::Size size, int seed)
{
	cv::Mat noise(size, CV_8UC1), out;
	cv::RNG rng(seed);
	rng.fill(noise, cv::RNG::UNIFORM, 0, 256);
	cv::GaussianBlur(noise, out, cv::Size(), 2.0);
	cv::normalize(out, out, 0, 255, cv::NORM_MINMAX);
	return out;
}

TEST(SiftAllocations, ASecondCallOnAnImageNoLargerAllocatesNothing)
{
	const cv::Mat large = texture({160, 160}, 1), other = texture({200, 150}, 2);
	const cv::Mat view = other(cv::Rect(30, 20, 128, 96)); // a view into a larger Mat
	Sift sift(SiftParams{}, cv::Size(160, 160));
	std::vector<cv::KeyPoint> keypoints;
	cv::Mat descriptors;
	const int first = sift.detect_and_compute(large, keypoints, descriptors);
	ASSERT_GT(first, 20);

	const long long before = allocations();
	const int again = sift.detect_and_compute(large, keypoints, descriptors);
	const int smaller = sift.detect_and_compute(view, keypoints, descriptors);
	const long long after = allocations();
	EXPECT_EQ(after - before, 0);
	EXPECT_EQ(again, first);
	EXPECT_GT(smaller, 10);
	EXPECT_EQ(descriptors.rows, smaller);

	// The counter counts: a fresh keypoint vector is reserved to the capacity, once.
	std::vector<cv::KeyPoint> fresh;
	const long long start = allocations();
	sift.detect_and_compute(large, fresh, descriptors);
	EXPECT_EQ(allocations() - start, 1);
	EXPECT_EQ(fresh.capacity(), size_t(sift.capacity()));
}

TEST(SiftAllocations, AnImageLargerThanTheMaximumIsRefusedWithoutAllocating)
{
	const cv::Mat wide = texture({161, 100}, 3), tall = texture({100, 161}, 4);
	Sift sift(SiftParams{}, cv::Size(160, 160));
	std::vector<cv::KeyPoint> keypoints(3);
	cv::Mat descriptors;
	const long long before = allocations();
	EXPECT_EQ(sift.detect_and_compute(wide, keypoints, descriptors), -1);
	EXPECT_EQ(sift.detect_and_compute(tall, keypoints, descriptors), -1);
	EXPECT_EQ(allocations() - before, 0);
	EXPECT_TRUE(keypoints.empty());
	EXPECT_TRUE(descriptors.empty());
}

} // namespace
