// The V4L2 camera's negotiation and streaming state machine against a scripted device
// (fake_v4l2_device.hpp). The real kernel path runs in a VM: scripts/vm-test.
#include "../platform/v4l2_camera.hpp"

#include "fake_v4l2_device.hpp"

#include <gtest/gtest.h>

#include <chrono>

using namespace handtrack;
using handtrack::testing::FakeV4l2Device;
using Event = FakeV4l2Device::Event;

namespace
{

V4l2DeviceInfo device(std::vector<V4l2FormatInfo> formats)
{
	V4l2DeviceInfo d;
	d.path = "/dev/video9";
	d.capture = d.streaming = true;
	d.formats = std::move(formats);
	return d;
}

V4l2FormatInfo format(std::uint32_t fourcc, std::vector<cv::Size> sizes,
		      std::vector<double> rates = {})
{
	V4l2FormatInfo f;
	f.fourcc = fourcc;
	for (cv::Size s : sizes)
		f.sizes.push_back(V4l2SizeInfo{s, rates});
	return f;
}

V4l2Choice choose(const V4l2DeviceInfo &d, V4l2Request r = {})
{
	V4l2Choice c;
	std::string error;
	EXPECT_TRUE(choose_format(d, r, c, &error)) << error;
	return c;
}

FakeV4l2Device yuyv_camera()
{
	FakeV4l2Device f;
	f.formats = {{V4L2_PIX_FMT_MJPEG, {{640, 480}}, {30}},
		     {V4L2_PIX_FMT_YUYV, {{320, 240}, {640, 480}}, {15, 30}}};
	return f;
}

Event frame(std::uint32_t sequence, std::int64_t timestamp_us = 1000000)
{
	Event e;
	e.sequence = sequence;
	e.timestamp_us = timestamp_us;
	return e;
}

} // namespace

TEST(V4l2Fourcc, RoundTripsAndRejectsOtherLengths)
{
	EXPECT_EQ(fourcc_from_string("YUYV"), V4L2_PIX_FMT_YUYV);
	EXPECT_EQ(fourcc_from_string("MJPG"), V4L2_PIX_FMT_MJPEG);
	EXPECT_EQ(fourcc_to_string(V4L2_PIX_FMT_NV12), "NV12");
	EXPECT_EQ(fourcc_to_string(V4L2_PIX_FMT_BGR24), "BGR3");
	EXPECT_EQ(fourcc_from_string("YUY"), 0u);
	EXPECT_EQ(fourcc_from_string("YUYVV"), 0u);
}

TEST(V4l2Negotiation, PrefersYuyvOverNv12AndMjpegAtTheSameSize)
{
	const auto d = device({format(V4L2_PIX_FMT_MJPEG, {{640, 480}}),
			       format(V4L2_PIX_FMT_NV12, {{640, 480}}),
			       format(V4L2_PIX_FMT_YUYV, {{640, 480}})});
	EXPECT_EQ(choose(d).fourcc, V4L2_PIX_FMT_YUYV);
	const auto no_yuyv = device({format(V4L2_PIX_FMT_MJPEG, {{640, 480}}),
				     format(V4L2_PIX_FMT_NV12, {{640, 480}})});
	EXPECT_EQ(choose(no_yuyv).fourcc, V4L2_PIX_FMT_NV12);
}

TEST(V4l2Negotiation, TheRequestedSizeBeatsTheFormatPreference)
{
	// YUYV only at 1280x720 and 320x240; MJPEG at the profile's 640x480.
	const auto d = device({format(V4L2_PIX_FMT_YUYV, {{1280, 720}, {320, 240}}),
			       format(V4L2_PIX_FMT_MJPEG, {{640, 480}})});
	const V4l2Choice c = choose(d);
	EXPECT_EQ(c.fourcc, V4L2_PIX_FMT_MJPEG);
	EXPECT_EQ(c.size, cv::Size(640, 480));
	V4l2Request small;
	small.size = {320, 240};
	EXPECT_EQ(choose(d, small).fourcc, V4L2_PIX_FMT_YUYV);
	EXPECT_EQ(choose(d, small).size, cv::Size(320, 240));
}

TEST(V4l2Negotiation, TakesTheNearestSizeByWidthPlusHeight)
{
	// |800-640| + |600-480| = 280 against |320-640| + |240-480| = 560.
	const auto d = device({format(V4L2_PIX_FMT_YUYV, {{320, 240}, {800, 600}})});
	EXPECT_EQ(choose(d).size, cv::Size(800, 600));
}

TEST(V4l2Negotiation, ClampsAndStepsARange)
{
	V4l2FormatInfo f;
	f.fourcc = V4L2_PIX_FMT_YUYV;
	f.stepwise = true;
	f.step = {16, 8};
	f.sizes = {V4l2SizeInfo{{160, 120}, {}}, V4l2SizeInfo{{1920, 1080}, {}}};
	V4l2Request r;
	r.size = {650, 485}; // 160 + 31*16 = 656 (490/16 = 30.6), 120 + 46*8 = 488 (365/8 = 45.6)
	EXPECT_EQ(choose(device({f}), r).size, cv::Size(656, 488));
	r.size = {4000, 50};
	EXPECT_EQ(choose(device({f}), r).size, cv::Size(1920, 120));
}

TEST(V4l2Negotiation, TakesTheListedRateNearestTheRequest)
{
	const auto d = device({format(V4L2_PIX_FMT_YUYV, {{640, 480}}, {15, 30, 60})});
	V4l2Request r;
	r.fps = 25; // 5 from 30, 10 from 15
	EXPECT_EQ(choose(d, r).fps, 30.0);
	r.fps = 50;
	EXPECT_EQ(choose(d, r).fps, 60.0);
	EXPECT_EQ(choose(d).fps, 30.0); // the default request
	const auto unlisted = device({format(V4L2_PIX_FMT_YUYV, {{640, 480}})});
	r.fps = 24;
	EXPECT_EQ(choose(unlisted, r).fps, 24.0);
}

TEST(V4l2Negotiation, ARequestedFormatNarrowsTheChoiceAndNamesWhatIsOffered)
{
	const auto d = device({format(V4L2_PIX_FMT_YUYV, {{640, 480}}),
			       format(V4L2_PIX_FMT_MJPEG, {{1280, 720}})});
	V4l2Request r;
	r.fourcc = V4L2_PIX_FMT_MJPEG;
	const V4l2Choice c = choose(d, r);
	EXPECT_EQ(c.fourcc, V4L2_PIX_FMT_MJPEG);
	EXPECT_EQ(c.size, cv::Size(1280, 720));

	r.fourcc = V4L2_PIX_FMT_GREY;
	V4l2Choice unused;
	std::string error;
	EXPECT_FALSE(choose_format(d, r, unused, &error));
	EXPECT_EQ(error, "/dev/video9: format GREY is not offered (the device offers YUYV, MJPG)");

	r.fourcc = fourcc_from_string("H264");
	EXPECT_FALSE(choose_format(d, r, unused, &error));
	EXPECT_NE(error.find("format=H264: handtrack converts only"), std::string::npos) << error;
}

TEST(V4l2Negotiation, ADeviceWithNoConvertibleFormatIsRefused)
{
	const auto d = device({format(fourcc_from_string("H264"), {{640, 480}})});
	V4l2Choice unused;
	std::string error;
	EXPECT_FALSE(choose_format(d, {}, unused, &error));
	EXPECT_EQ(error, "/dev/video9: no format handtrack converts (the device offers H264)");
}

TEST(V4l2Camera, StartsNegotiatedStreamingAllBuffersQueued)
{
	FakeV4l2Device fake = yuyv_camera();
	V4l2Camera camera(fake);
	std::string error;
	ASSERT_TRUE(camera.start(FakeV4l2Device::kPath, {}, &error)) << error;
	EXPECT_EQ(fake.set_format.pixelformat, V4L2_PIX_FMT_YUYV);
	EXPECT_EQ(fake.set_format.width, 640u);
	EXPECT_EQ(fake.set_format.height, 480u);
	EXPECT_EQ(fake.set_interval.numerator, 1000u); // 1000 / 30000 s
	EXPECT_EQ(fake.set_interval.denominator, 30000u);
	EXPECT_EQ(fake.requested_buffers, 4u);
	EXPECT_EQ(fake.queued.size(), 4u);
	EXPECT_EQ(fake.mapped, 4);
	EXPECT_TRUE(fake.streaming);
	EXPECT_EQ(camera.fourcc(), V4L2_PIX_FMT_YUYV);
	EXPECT_EQ(camera.bytes_per_line(), 1280u);
	EXPECT_EQ(camera.fps(), 30.0);
	EXPECT_EQ(camera.device().card, "Fake camera");
	camera.stop();
	EXPECT_FALSE(fake.streaming);
	EXPECT_EQ(fake.mapped, 0);
	EXPECT_EQ(fake.open_count, 0);
}

TEST(V4l2Camera, AShortBufferGrantIsAClearError)
{
	FakeV4l2Device fake = yuyv_camera();
	fake.granted = 1;
	V4l2Camera camera(fake);
	std::string error;
	EXPECT_FALSE(camera.start(FakeV4l2Device::kPath, {}, &error));
	EXPECT_EQ(error, std::string(FakeV4l2Device::kPath) +
				 ": the driver granted 1 buffer(s) of the 4 asked for; streaming "
				 "needs at least 2");
	EXPECT_EQ(fake.open_count, 0); // closed again
	fake.granted = 2;
	EXPECT_TRUE(camera.start(FakeV4l2Device::kPath, {}, &error)) << error;
	EXPECT_EQ(camera.buffer_count(), 2);
}

TEST(V4l2Camera, OpenErrorsNameTheDeviceAndTheCause)
{
	FakeV4l2Device fake = yuyv_camera();
	V4l2Camera camera(fake);
	std::string error;
	EXPECT_FALSE(camera.start("/dev/video77", {}, &error));
	EXPECT_EQ(error, "/dev/video77: cannot open: no such device");
	fake.open_errno = EBUSY;
	EXPECT_FALSE(camera.start(FakeV4l2Device::kPath, {}, &error));
	EXPECT_EQ(error, std::string(FakeV4l2Device::kPath) +
				 ": cannot open: device busy (another program is using it)");
}

TEST(V4l2Camera, EagainIsRetriedWithinTheTimeout)
{
	FakeV4l2Device fake = yuyv_camera();
	fake.script = {Event{Event::Again}, Event{Event::Again}, frame(7)};
	V4l2Camera camera(fake);
	ASSERT_TRUE(camera.start(FakeV4l2Device::kPath, {}, nullptr));
	V4l2Frame f;
	ASSERT_EQ(camera.next(f, 1000), V4l2Camera::Next::Frame);
	EXPECT_EQ(f.sequence, 7u);
	EXPECT_EQ(f.bytes, 640u * 480 * 2);
	EXPECT_EQ(fake.queued.size(), 3u); // one buffer is with us
	EXPECT_TRUE(camera.release(f));
	EXPECT_EQ(fake.queued.size(), 4u);
	// Nothing more scripted: a timeout, not a loss.
	EXPECT_EQ(camera.next(f, 60), V4l2Camera::Next::Timeout);
}

TEST(V4l2Camera, EnodevMidStreamIsALoss)
{
	FakeV4l2Device fake = yuyv_camera();
	fake.script = {frame(0), Event{Event::NoDevice}};
	V4l2Camera camera(fake);
	ASSERT_TRUE(camera.start(FakeV4l2Device::kPath, {}, nullptr));
	V4l2Frame f;
	ASSERT_EQ(camera.next(f, 1000), V4l2Camera::Next::Frame);
	ASSERT_TRUE(camera.release(f));
	EXPECT_EQ(camera.next(f, 1000), V4l2Camera::Next::Lost);
	EXPECT_EQ(camera.error(),
		  std::string(FakeV4l2Device::kPath) + ": VIDIOC_DQBUF: No such device");
}

TEST(V4l2Camera, SequenceGapsAreCountedAsDroppedByTheCamera)
{
	FakeV4l2Device fake = yuyv_camera();
	for (std::uint32_t s : {10u, 11u, 14u, 15u, 19u})
		fake.script.push_back(frame(s));
	V4l2Camera camera(fake);
	ASSERT_TRUE(camera.start(FakeV4l2Device::kPath, {}, nullptr));
	V4l2Frame f;
	for (int i = 0; i < 5; ++i) {
		ASSERT_EQ(camera.next(f, 1000), V4l2Camera::Next::Frame);
		camera.release(f);
	}
	EXPECT_EQ(camera.camera_dropped(), 2 + 3); // 12, 13 and 16, 17, 18
}

TEST(V4l2Camera, TimestampsComeFromTheBufferWhenMonotonic)
{
	FakeV4l2Device fake = yuyv_camera();
	fake.script = {frame(0, 12345678)};
	Event untimed = frame(1, 999);
	untimed.monotonic = false;
	fake.script.push_back(untimed);
	V4l2Camera camera(fake);
	ASSERT_TRUE(camera.start(FakeV4l2Device::kPath, {}, nullptr));
	V4l2Frame f;
	ASSERT_EQ(camera.next(f, 1000), V4l2Camera::Next::Frame);
	EXPECT_TRUE(f.driver_timestamp);
	EXPECT_EQ(f.timestamp_ns, 12345678000);
	camera.release(f);

	const auto before = std::chrono::steady_clock::now().time_since_epoch();
	ASSERT_EQ(camera.next(f, 1000), V4l2Camera::Next::Frame);
	const auto after = std::chrono::steady_clock::now().time_since_epoch();
	EXPECT_FALSE(f.driver_timestamp);
	EXPECT_GE(f.timestamp_ns, std::chrono::nanoseconds(before).count());
	EXPECT_LE(f.timestamp_ns, std::chrono::nanoseconds(after).count());
}

TEST(V4l2Camera, AFlaggedBufferIsCountedAndGoesBack)
{
	FakeV4l2Device fake = yuyv_camera();
	Event bad = frame(0);
	bad.kind = Event::Flagged;
	fake.script = {bad, frame(1)};
	V4l2Camera camera(fake);
	ASSERT_TRUE(camera.start(FakeV4l2Device::kPath, {}, nullptr));
	V4l2Frame f;
	EXPECT_EQ(camera.next(f, 1000), V4l2Camera::Next::Corrupt);
	EXPECT_EQ(camera.corrupt(), 1);
	EXPECT_EQ(fake.queued.size(), 4u);
	ASSERT_EQ(camera.next(f, 1000), V4l2Camera::Next::Frame);
	EXPECT_EQ(f.sequence, 1u);
}

TEST(V4l2Camera, InterruptEndsAWaitAtOnce)
{
	FakeV4l2Device fake = yuyv_camera();
	V4l2Camera camera(fake);
	ASSERT_TRUE(camera.start(FakeV4l2Device::kPath, {}, nullptr));
	camera.interrupt();
	V4l2Frame f;
	EXPECT_EQ(camera.next(f, 60000), V4l2Camera::Next::Stopped);
}
