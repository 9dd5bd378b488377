// The overlay's own PNG and JPEG encoders (platform/image_encoder.cpp), read back with OpenCV's
// decoders: PNG must give back every pixel; JPEG must be baseline 4:2:0 with the IJG tables of
// its quality, and decode closer to the image as the quality rises.
#include "../platform/image_encoder.hpp"

#include "handtrack/synthetic_scene.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <string>
#include <vector>

using namespace handtrack;

namespace
{

cv::Mat scene_frame()
{
	SyntheticScene scene("crossing");
	cv::Mat bgr;
	SceneTruth truth;
	scene.render(30, bgr, truth);
	return bgr;
}

cv::Mat noise(cv::Size size)
{
	cv::Mat m(size, CV_8UC3);
	cv::RNG rng(7);
	rng.fill(m, cv::RNG::UNIFORM, 0, 256);
	return m;
}

int differing_pixels(const cv::Mat &a, const cv::Mat &b)
{
	cv::Mat diff;
	cv::absdiff(a, b, diff);
	return cv::countNonZero(diff.reshape(1));
}

} // namespace

TEST(PngEncoder, GivesBackEveryPixelOfAFrameAndOfOddSizes)
{
	std::vector<unsigned char> png;
	std::string error;
	for (const cv::Mat &image : {scene_frame(), noise({1, 1}), noise({641, 3}), noise({3, 97})})
		for (int level : {0, 1, 9}) {
			ASSERT_TRUE(encode_png(image, level, png, &error)) << error;
			// The signature, then IHDR with the width and height big-endian.
			ASSERT_GT(png.size(), 33u);
			EXPECT_EQ(std::string(png.begin() + 1, png.begin() + 4), "PNG");
			EXPECT_EQ((png[16] << 24) | (png[17] << 16) | (png[18] << 8) | png[19],
				  image.cols);
			EXPECT_EQ((png[20] << 24) | (png[21] << 16) | (png[22] << 8) | png[23],
				  image.rows);
			const cv::Mat back = cv::imdecode(png, cv::IMREAD_UNCHANGED);
			ASSERT_EQ(back.type(), CV_8UC3);
			ASSERT_EQ(back.size(), image.size());
			EXPECT_EQ(differing_pixels(back, image), 0)
				<< image.size() << " level " << level;
		}
}

TEST(PngEncoder, ARowViewIsReadThroughItsStride)
{
	const cv::Mat frame = scene_frame();
	const cv::Mat part = frame(cv::Rect(13, 7, 101, 50)); // not continuous
	std::vector<unsigned char> png;
	std::string error;
	ASSERT_TRUE(encode_png(part, 1, png, &error)) << error;
	EXPECT_EQ(differing_pixels(cv::imdecode(png, cv::IMREAD_COLOR), part), 0);
}

TEST(PngEncoder, RefusesWhatIsNotAColourImage)
{
	std::vector<unsigned char> png{1, 2, 3};
	std::string error;
	EXPECT_FALSE(encode_png(cv::Mat(4, 4, CV_8UC1), 1, png, &error));
	EXPECT_EQ(error, "PNG: the image must be a non-empty CV_8UC3");
	EXPECT_TRUE(png.empty());
	EXPECT_FALSE(encode_png(cv::Mat(), 1, png, &error));
}

// The first entry of the IJG quantisation table for quality q, from the standard table's
// first entry (16 luma, 17 chroma) and libjpeg's scaling (jcparam.c: 5000 / q under 50,
// else 200 - 2q, in percent, rounded down after adding 50).
int ijg_quantiser(int base, int quality)
{
	const int scale = quality < 50 ? 5000 / quality : 200 - 2 * quality;
	return std::clamp((base * scale + 50) / 100, 1, 255);
}

TEST(JpegEncoder, WritesBaseline420WithTheIjgTablesForItsQuality)
{
	JpegEncoder encoder;
	std::vector<unsigned char> jpeg;
	std::string error;
	const cv::Mat frame = scene_frame();
	double previous_error = 1e9;
	for (int quality : {30, 50, 80, 95}) {
		ASSERT_TRUE(encoder.encode(frame, quality, jpeg, &error)) << error;
		ASSERT_GE(jpeg.size(), 4u);
		EXPECT_EQ(jpeg[0], 0xFF); // SOI
		EXPECT_EQ(jpeg[1], 0xD8);
		EXPECT_EQ(jpeg[jpeg.size() - 2], 0xFF); // EOI
		EXPECT_EQ(jpeg.back(), 0xD9);
		std::vector<int> first_quantisers;
		bool baseline = false;
		for (std::size_t i = 2; i + 20 < jpeg.size() && jpeg[i] == 0xFF;) {
			const int marker = jpeg[i + 1];
			const std::size_t length = (jpeg[i + 2] << 8) | jpeg[i + 3];
			if (marker == 0xDB) // DQT: Pq/Tq, then 64 entries
				first_quantisers.push_back(jpeg[i + 5]);
			if (marker == 0xC0) { // SOF0: P, Y, X, Nf, then Ci, HiVi, Tqi
				baseline = true;
				EXPECT_EQ((jpeg[i + 5] << 8) | jpeg[i + 6], frame.rows);
				EXPECT_EQ((jpeg[i + 7] << 8) | jpeg[i + 8], frame.cols);
				ASSERT_EQ(jpeg[i + 9], 3);
				EXPECT_EQ(jpeg[i + 11], 0x22); // Y: 2x2, so Cb and Cr are 4:2:0
				EXPECT_EQ(jpeg[i + 14], 0x11);
				EXPECT_EQ(jpeg[i + 17], 0x11);
			}
			if (marker == 0xDA) // SOS: the entropy-coded data follows
				break;
			i += 2 + length;
		}
		EXPECT_TRUE(baseline) << quality;
		EXPECT_EQ(first_quantisers, (std::vector<int>{ijg_quantiser(16, quality),
							      ijg_quantiser(17, quality)}))
			<< quality;
		const cv::Mat back = cv::imdecode(jpeg, cv::IMREAD_COLOR);
		ASSERT_EQ(back.size(), frame.size());
		// Lossy, but less so as the quality rises.
		const double mean_error =
			cv::norm(back, frame, cv::NORM_L1) / double(frame.total() * 3);
		EXPECT_LT(mean_error, previous_error) << quality;
		previous_error = mean_error;
	}
	EXPECT_LT(previous_error, 2.0); // at quality 95, under 2 levels in 255 on average
}

TEST(JpegEncoder, RefusesWhatIsNotAColourImage)
{
	JpegEncoder encoder;
	std::vector<unsigned char> jpeg;
	std::string error;
	EXPECT_FALSE(encoder.encode(cv::Mat(4, 4, CV_8UC4), 80, jpeg, &error));
	EXPECT_EQ(error, "JPEG: the image must be a non-empty CV_8UC3");
	EXPECT_TRUE(jpeg.empty());
}
