// The V4L2 source on a scripted device: URI options, frames converted into the caller's frame,
// corrupt frames counted and skipped, loss and timeout reported as lost, and a capture thread
// that reopens a lost source and says so.
#include "../platform/capture_thread.hpp"
#include "../platform/v4l2_source.hpp"

#include "fake_v4l2_device.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <thread>

using namespace handtrack;
using handtrack::testing::FakeV4l2Device;
using Event = FakeV4l2Device::Event;
using namespace std::chrono_literals;

namespace
{

// A YUYV frame of luma y (neutral chroma) over the whole buffer.
Event grey_frame(std::uint32_t sequence, std::uint8_t y)
{
	Event e;
	e.sequence = sequence;
	e.timestamp_us = 5000000 + sequence * 33333;
	e.fill = [y](std::uint8_t *p, std::size_t n) {
		for (std::size_t i = 0; i < n; i += 2) {
			p[i] = y;
			p[i + 1] = 128;
		}
		return n;
	};
	return e;
}

FakeV4l2Device camera()
{
	FakeV4l2Device f;
	f.formats = {{V4L2_PIX_FMT_YUYV, {{320, 240}, {640, 480}}, {30}}};
	return f;
}

std::string uri(const std::string &options = "")
{
	return std::string(FakeV4l2Device::kPath) + options;
}

} // namespace

TEST(V4l2Uri, ParsesEveryOption)
{
	V4l2Uri u;
	std::string error;
	ASSERT_TRUE(parse_v4l2_uri(
		"/dev/video3?format=mjpeg&size=1280x720&fps=60&buffers=6&timeout_ms=500", u,
		&error))
		<< error;
	EXPECT_EQ(u.path, "/dev/video3");
	EXPECT_EQ(u.request.fourcc, V4L2_PIX_FMT_MJPEG);
	EXPECT_EQ(u.request.size, cv::Size(1280, 720));
	EXPECT_EQ(u.request.fps, 60.0);
	EXPECT_EQ(u.request.buffers, 6);
	EXPECT_EQ(u.timeout_ms, 500);
	ASSERT_TRUE(parse_v4l2_uri("/dev/video0", u, &error));
	EXPECT_EQ(u.request.fourcc, 0u);
	EXPECT_TRUE(u.request.size.empty());
}

TEST(V4l2Uri, BadOptionsNameThemselves)
{
	V4l2Uri u;
	std::string error;
	const std::pair<const char *, const char *> cases[] = {
		{"", "no device path (expected v4l2:/dev/videoN)"},
		{"/dev/video0?fmt=YUYV",
		 "unknown option 'fmt' (format, size, fps, buffers, timeout_ms)"},
		{"/dev/video0?format=H264",
		 "format=H264: expected YUYV, NV12, MJPG, GREY, BGR3 or RGB3"},
		{"/dev/video0?size=640", "size=640: expected WIDTHxHEIGHT, each 1 to 8192"},
		{"/dev/video0?fps=0",
		 "fps=0: expected a whole number of frames per second, 1 to 1000"},
		{"/dev/video0?buffers=1", "buffers=1: expected 2 to 32 buffers"},
		{"/dev/video0?size", "option 'size' has no value (KEY=VALUE)"},
	};
	for (const auto &[text, message] : cases) {
		EXPECT_FALSE(parse_v4l2_uri(text, u, &error)) << text;
		EXPECT_EQ(error, message) << text;
	}
}

TEST(V4l2Source, ConvertsIntoTheCallersFrameWithTheDevicesTime)
{
	FakeV4l2Device fake = camera();
	fake.script = {grey_frame(0, 126), grey_frame(1, 235)};
	std::string error;
	auto source = open_v4l2_source(uri(), {}, &error, fake);
	ASSERT_TRUE(source) << error;
	EXPECT_EQ(source->size(), cv::Size(640, 480));
	EXPECT_FALSE(source->can_wait());
	EXPECT_EQ(source->describe(), "v4l2:" + uri() + " (Fake camera, YUYV, 4 buffers)");
	cv::Mat slot(480, 640, CV_8UC3);
	const std::uint8_t *memory = slot.data;
	FrameInfo info;
	ASSERT_TRUE(source->read(slot, info));
	EXPECT_EQ(slot.data, memory);
	EXPECT_EQ(slot.at<cv::Vec3b>(239, 319), cv::Vec3b(128, 128, 128));
	EXPECT_EQ(info.timestamp_ns, 5000000000);
	EXPECT_TRUE(info.device_timestamp);
	ASSERT_TRUE(source->read(slot, info));
	EXPECT_EQ(slot.at<cv::Vec3b>(0, 0), cv::Vec3b(255, 255, 255));
	EXPECT_EQ(info.sequence, 1);
	EXPECT_EQ(fake.queued.size(), 4u); // every buffer went back
}

TEST(V4l2Source, TheProfileSizeIsAskedForUnlessTheUriSaysOtherwise)
{
	FakeV4l2Device fake = camera();
	SourceHints hints;
	hints.size = {320, 240};
	hints.buffers = 3;
	auto a = open_v4l2_source(uri(), hints, nullptr, fake);
	ASSERT_TRUE(a);
	EXPECT_EQ(a->size(), cv::Size(320, 240));
	EXPECT_EQ(fake.requested_buffers, 3u);
	a.reset();
	auto b = open_v4l2_source(uri("?size=640x480&buffers=5"), hints, nullptr, fake);
	ASSERT_TRUE(b);
	EXPECT_EQ(b->size(), cv::Size(640, 480));
	EXPECT_EQ(fake.requested_buffers, 5u);
}

TEST(V4l2Source, CorruptFramesAreCountedAndSkipped)
{
	FakeV4l2Device fake = camera();
	Event flagged = grey_frame(0, 50);
	flagged.kind = Event::Flagged;
	Event short_frame = grey_frame(1, 60);
	short_frame.fill = [](std::uint8_t *, std::size_t n) { return n / 2; };
	Event untimed = grey_frame(2, 126);
	untimed.monotonic = false;
	fake.script = {flagged, short_frame, untimed};
	auto source = open_v4l2_source(uri(), {}, nullptr, fake);
	ASSERT_TRUE(source);
	cv::Mat slot(480, 640, CV_8UC3);
	FrameInfo info;
	ASSERT_TRUE(source->read(slot, info));
	EXPECT_EQ(info.sequence, 2);
	EXPECT_FALSE(info.device_timestamp);
	EXPECT_EQ(slot.at<cv::Vec3b>(0, 0), cv::Vec3b(128, 128, 128));
	const SourceCounters c = source->counters();
	EXPECT_EQ(c.corrupt, 2);
	EXPECT_EQ(c.camera_dropped, 0);
	EXPECT_EQ(c.host_timestamps, 1);
}

TEST(V4l2Source, LossAndSilenceEndTheReadAsLost)
{
	FakeV4l2Device fake = camera();
	fake.script = {grey_frame(0, 126), Event{Event::NoDevice}};
	auto source = open_v4l2_source(uri("?timeout_ms=100"), {}, nullptr, fake);
	ASSERT_TRUE(source);
	cv::Mat slot(480, 640, CV_8UC3);
	FrameInfo info;
	ASSERT_TRUE(source->read(slot, info));
	EXPECT_FALSE(source->read(slot, info));
	EXPECT_TRUE(source->lost());
	EXPECT_EQ(source->lost_reason(), uri() + ": VIDIOC_DQBUF: No such device");

	FakeV4l2Device quiet = camera();
	auto silent = open_v4l2_source(uri("?timeout_ms=100"), {}, nullptr, quiet);
	ASSERT_TRUE(silent);
	EXPECT_FALSE(silent->read(slot, info));
	EXPECT_TRUE(silent->lost());
	EXPECT_EQ(silent->lost_reason(), uri() + ": no frame for 100 ms");
}

TEST(V4l2Source, InterruptEndsAReadWithoutALoss)
{
	FakeV4l2Device fake = camera();
	auto source = open_v4l2_source(uri(), {}, nullptr, fake);
	ASSERT_TRUE(source);
	std::thread stopper([&] {
		std::this_thread::sleep_for(30ms);
		source->interrupt();
	});
	cv::Mat slot(480, 640, CV_8UC3);
	FrameInfo info;
	const auto t0 = std::chrono::steady_clock::now();
	EXPECT_FALSE(source->read(slot, info));
	stopper.join();
	EXPECT_FALSE(source->lost());
	EXPECT_LT(std::chrono::steady_clock::now() - t0, 1s) << "the 2 s timeout did not run out";
}

TEST(V4l2Source, TheCaptureThreadReopensALostCameraAndSaysSo)
{
	// Device 1 gives two frames and fails; the first reopen fails (the device is away), the
	// second finds device 2, which delivers again.
	FakeV4l2Device first = camera(), second = camera();
	first.script = {grey_frame(0, 126), grey_frame(1, 126), Event{Event::NoDevice}};
	for (std::uint32_t s = 0; s < 3; ++s)
		second.script.push_back(grey_frame(s, 235));
	FrameRing ring(4, {640, 480}, CV_8UC3);
	int reopens = 0;
	CaptureOptions options;
	options.max_frames = 5;
	CaptureThread capture(open_v4l2_source(uri(), {}, nullptr, first), ring, options,
			      [&](std::string *why) -> std::unique_ptr<FrameSource> {
				      if (++reopens == 1) {
					      *why = "still away";
					      return nullptr;
				      }
				      return open_v4l2_source(uri(), {}, why, second);
			      });
	EXPECT_TRUE(capture.source_state().live);
	capture.start();
	std::vector<std::uint8_t> luma;
	std::vector<std::int64_t> changes_seen;
	std::int64_t last_changes = 0;
	while (!(capture.finished() && ring.begin_read() == nullptr)) {
		if (capture.source_changes() != last_changes) {
			last_changes = capture.source_changes();
			changes_seen.push_back(last_changes);
		}
		const FrameRing::Slot *slot = ring.begin_read();
		if (slot == nullptr) {
			ring.wait_read(5ms);
			continue;
		}
		luma.push_back(slot->image.at<cv::Vec3b>(0, 0)[0]);
		ring.end_read();
	}
	capture.join();
	EXPECT_EQ(luma, (std::vector<std::uint8_t>{128, 128, 255, 255, 255}));
	EXPECT_EQ(reopens, 2);
	const CaptureThread::SourceState state = capture.source_state();
	EXPECT_TRUE(state.live);
	EXPECT_EQ(state.losses, 1);
	EXPECT_EQ(state.reason, "still away") << "the last failed reopen's error";
	EXPECT_EQ(capture.source_changes(), 2); // lost, then live
	EXPECT_EQ(capture.captured(), 5);
}
