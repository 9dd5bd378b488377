// Morphology against OpenCV's own dilate, erode and morphologyEx, pixel for pixel, on every
// structuring-element shape and on images from one pixel to a frame, binary and grey.
#include "handtrack/morphology.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <random>

using handtrack::Morphology;

namespace
{

cv::Mat random_image(cv::Size size, bool binary, std::mt19937 &rng)
{
	cv::Mat m(size, CV_8UC1);
	std::uniform_int_distribution<int> value(0, 255), coin(0, 3);
	for (int y = 0; y < m.rows; ++y)
		for (int x = 0; x < m.cols; ++x)
			m.at<std::uint8_t>(y, x) =
				std::uint8_t(binary ? (coin(rng) == 0 ? 255 : 0) : value(rng));
	return m;
}

bool same(const cv::Mat &a, const cv::Mat &b)
{
	return a.size() == b.size() && a.type() == b.type() && cv::countNonZero(a != b) == 0;
}

} // namespace

TEST(Morphology, EveryShapeAndSizeIsOpenCvsResult)
{
	std::mt19937 rng(1216);
	const cv::Size images[] = {{1, 1}, {2, 5}, {7, 3}, {13, 11}, {64, 48}, {320, 240}};
	int checked = 0;
	for (int shape : {cv::MORPH_RECT, cv::MORPH_ELLIPSE, cv::MORPH_CROSS}) {
		for (const cv::Size k :
		     {cv::Size(1, 1), cv::Size(3, 3), cv::Size(5, 5), cv::Size(7, 7),
		      cv::Size(11, 11), cv::Size(2, 4), cv::Size(6, 3), cv::Size(9, 5),
		      // rows wider than kDirectWidth (16): the running extremes
		      cv::Size(17, 3), cv::Size(21, 21)}) {
			const cv::Mat element = cv::getStructuringElement(shape, k);
			Morphology m(element);
			ASSERT_TRUE(m.valid()) << shape << " " << k;
			for (const cv::Size size : images) {
				for (bool binary : {true, false}) {
					SCOPED_TRACE(testing::Message()
						     << "shape " << shape << ", " << k << ", image "
						     << size << (binary ? " binary" : " grey"));
					const cv::Mat src = random_image(size, binary, rng);
					cv::Mat ours, theirs;
					m.dilate(src, ours);
					cv::dilate(src, theirs, element);
					ASSERT_TRUE(same(ours, theirs)) << "dilate";
					m.erode(src, ours);
					cv::erode(src, theirs, element);
					ASSERT_TRUE(same(ours, theirs)) << "erode";
					m.open(src, ours);
					cv::morphologyEx(src, theirs, cv::MORPH_OPEN, element);
					ASSERT_TRUE(same(ours, theirs)) << "open";
					m.close(src, ours);
					cv::morphologyEx(src, theirs, cv::MORPH_CLOSE, element);
					ASSERT_TRUE(same(ours, theirs)) << "close";
					++checked;
				}
			}
		}
	}
	EXPECT_EQ(checked, 3 * 10 * 6 * 2);
}

TEST(Morphology, InPlaceAndIntoTheSameBufferEachTime)
{
	std::mt19937 rng(7);
	const cv::Mat element = cv::getStructuringElement(cv::MORPH_ELLIPSE, {5, 5});
	Morphology m(element);
	cv::Mat image = random_image({40, 30}, true, rng), expected;
	cv::morphologyEx(image, expected, cv::MORPH_CLOSE, element);
	m.close(image, image);
	EXPECT_TRUE(same(image, expected));
	// A second image of the size goes into the buffers of the first.
	cv::Mat out;
	m.close(random_image({40, 30}, true, rng), out);
	const std::uint8_t *data = out.data;
	m.close(random_image({40, 30}, false, rng), out);
	EXPECT_EQ(out.data, data);
}

TEST(Morphology, AnElementRowOfTwoRunsIsRefusedAndChangesNothing)
{
	const cv::Mat element = (cv::Mat_<std::uint8_t>(3, 3) << 0, 1, 0, 1, 0, 1, 0, 1, 0);
	Morphology m(element);
	EXPECT_FALSE(m.valid());
	EXPECT_FALSE(Morphology(cv::Mat()).valid());
	cv::Mat dst(2, 2, CV_8UC1, cv::Scalar(9));
	m.dilate(cv::Mat(2, 2, CV_8UC1, cv::Scalar(200)), dst);
	EXPECT_EQ(cv::countNonZero(dst != 9), 0);
}
