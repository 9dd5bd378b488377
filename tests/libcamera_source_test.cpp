// The libcamera back end's mapping logic: DRM formats to the converter's V4L2 formats, the
// negotiation it shares with V4L2, and camera selection. Streaming itself needs a camera: the
// vimc run in scripts/vm-test.
#include "../platform/libcamera_source.hpp"

#include <gtest/gtest.h>

#include <linux/videodev2.h>

using namespace handtrack;

namespace
{

constexpr std::uint32_t drm(char a, char b, char c, char d)
{
	return std::uint32_t(a) | std::uint32_t(b) << 8 | std::uint32_t(c) << 16 |
	       std::uint32_t(d) << 24;
}

} // namespace

TEST(LibcameraSource, DrmFormatsMapToTheSameMemoryLayoutInV4l2)
{
	EXPECT_EQ(v4l2_fourcc_for_drm(drm('Y', 'U', 'Y', 'V')), V4L2_PIX_FMT_YUYV);
	EXPECT_EQ(v4l2_fourcc_for_drm(drm('N', 'V', '1', '2')), V4L2_PIX_FMT_NV12);
	EXPECT_EQ(v4l2_fourcc_for_drm(drm('M', 'J', 'P', 'G')), V4L2_PIX_FMT_MJPEG);
	EXPECT_EQ(v4l2_fourcc_for_drm(drm('R', '8', ' ', ' ')), V4L2_PIX_FMT_GREY);
	// DRM names packed words, little-endian: RGB888 is B, G, R in memory, V4L2's BGR3.
	EXPECT_EQ(v4l2_fourcc_for_drm(drm('R', 'G', '2', '4')), V4L2_PIX_FMT_BGR24);
	EXPECT_EQ(v4l2_fourcc_for_drm(drm('B', 'G', '2', '4')), V4L2_PIX_FMT_RGB24);
	EXPECT_EQ(v4l2_fourcc_for_drm(drm('X', 'R', '2', '4')), 0u); // 4 bytes a pixel
	EXPECT_EQ(v4l2_fourcc_for_drm(drm('B', 'A', '8', '1')), 0u); // raw Bayer
}

TEST(LibcameraSource, NegotiatesAsV4l2DoesAndLeavesOutWhatItCannotConvert)
{
	// vimc through libcamera 0.0.3 offers BGR888 and RGB888 (scripts/vm-test, part d); XRGB8888
	// stands for a format the converter does not take.
	const std::vector<LibcameraFormat> formats = {
		{drm('B', 'G', '2', '4'), {{640, 480}, {1920, 1080}}},
		{drm('X', 'R', '2', '4'), {{640, 480}}},
		{drm('R', 'G', '2', '4'), {{640, 480}}},
	};
	const V4l2DeviceInfo view = negotiation_view("/base/vimc", formats);
	ASSERT_EQ(view.formats.size(), 2u);
	EXPECT_EQ(view.formats[0].fourcc, V4L2_PIX_FMT_RGB24);
	EXPECT_EQ(view.formats[1].fourcc, V4L2_PIX_FMT_BGR24);
	V4l2Choice c;
	std::string error;
	ASSERT_TRUE(choose_format(view, {}, c, &error)) << error;
	EXPECT_EQ(c.fourcc, V4L2_PIX_FMT_BGR24); // BGR3 before RGB3
	EXPECT_EQ(c.size, cv::Size(640, 480));
	V4l2Request big;
	big.size = {1920, 1080};
	ASSERT_TRUE(choose_format(view, big, c, &error));
	EXPECT_EQ(c.fourcc, V4L2_PIX_FMT_RGB24);
	EXPECT_EQ(c.size, cv::Size(1920, 1080));
}

TEST(LibcameraSource, SelectsByIdOrIndexAndListsTheCamerasOtherwise)
{
	const std::vector<std::string> ids = {"/base/a", "/base/b"};
	EXPECT_EQ(select_camera(ids, "/base/b", nullptr), 1);
	EXPECT_EQ(select_camera(ids, "0", nullptr), 0);
	std::string error;
	EXPECT_EQ(select_camera(ids, "2", &error), -1);
	EXPECT_EQ(error, "libcamera:2: no such camera (0 = /base/a, 1 = /base/b)");
	EXPECT_EQ(select_camera({}, "0", &error), -1);
	EXPECT_EQ(error, "libcamera:0: no such camera (libcamera finds none)");
}

TEST(LibcameraSource, AnUnknownCameraIsAClearError)
{
	std::string error;
	EXPECT_FALSE(open_libcamera_source("/no/such/camera", {}, &error));
	EXPECT_NE(error.find("libcamera:/no/such/camera: no such camera"), std::string::npos)
		<< error;
	EXPECT_FALSE(open_libcamera_source("0?fps=0", {}, &error));
	EXPECT_EQ(error, "fps=0: expected a whole number of frames per second, 1 to 1000");
}
