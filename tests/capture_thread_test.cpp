// CaptureThread with a real synthetic source into a real FrameRing: frames arrive whole and
// numbered, the limit and the loop hold, and waiting for the tracker loses nothing.
#include "../platform/capture_thread.hpp"

#include "handtrack/source.hpp"
#include "handtrack/synthetic_scene.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <thread>

using namespace handtrack;
using namespace std::chrono_literals;

namespace
{

std::unique_ptr<FrameSource> scene(const char *uri)
{
	std::string error;
	auto s = open_source(uri, &error);
	EXPECT_TRUE(s) << error;
	return s;
}

// Reads the ring until capture finished and the ring is empty; returns the sequences seen,
// checking each frame against the renderer.
std::vector<std::int64_t> drain(FrameRing &ring, const CaptureThread &capture,
				const SyntheticScene &truth, bool slow)
{
	std::vector<std::int64_t> seen;
	cv::Mat expected;
	SceneTruth unused;
	for (;;) {
		const FrameRing::Slot *slot = ring.begin_read();
		if (slot == nullptr) {
			const bool last = capture.finished();
			if (!ring.wait_read(20ms) && last)
				break;
			continue;
		}
		seen.push_back(slot->sequence);
		truth.render(int(slot->sequence % truth.frame_count()), expected, unused);
		EXPECT_EQ(cv::norm(slot->image, expected, cv::NORM_INF), 0.0)
			<< "frame " << slot->sequence;
		if (slow)
			std::this_thread::sleep_for(3ms);
		ring.end_read();
	}
	return seen;
}

} // namespace

TEST(CaptureThread, WaitingForTheTrackerLosesNothingAndLoops)
{
	SyntheticScene truth("basic");
	FrameRing ring(2, truth.size(), CV_8UC3);
	CaptureOptions o;
	o.paced = false;
	o.wait_for_tracker = true;
	o.loop = true;
	o.max_frames = truth.frame_count() + 10; // into the second pass
	CaptureThread capture(scene("synthetic:basic"), ring, o,
			      [](std::string *e) { return open_source("synthetic:basic", e); });
	capture.start();
	const std::vector<std::int64_t> seen = drain(ring, capture, truth, true);
	capture.join();
	ASSERT_EQ(std::int64_t(seen.size()), o.max_frames);
	for (std::size_t i = 0; i < seen.size(); ++i)
		ASSERT_EQ(seen[i], std::int64_t(i));
	EXPECT_EQ(ring.dropped(), 0);
	EXPECT_EQ(capture.captured(), o.max_frames);
	EXPECT_TRUE(capture.error().empty());
}

TEST(CaptureThread, WithoutWaitingASlowReaderLosesTheOldest)
{
	SyntheticScene truth("basic");
	FrameRing ring(2, truth.size(), CV_8UC3);
	CaptureOptions o;
	o.paced = false;
	o.max_frames = 60;
	CaptureThread capture(scene("synthetic:basic"), ring, o, {});
	capture.start();
	const std::vector<std::int64_t> seen = drain(ring, capture, truth, true);
	capture.join();
	ASSERT_FALSE(seen.empty());
	EXPECT_EQ(seen.back(), 59); // the newest is never dropped
	EXPECT_EQ(std::int64_t(seen.size()) + ring.dropped(), 60);
	EXPECT_TRUE(std::is_sorted(seen.begin(), seen.end()));
}

TEST(CaptureThread, StopBeforeStartFinishesAtOnce)
{
	FrameRing ring(2, cv::Size(640, 480), CV_8UC3);
	CaptureThread capture(scene("synthetic:basic"), ring, CaptureOptions{}, {});
	EXPECT_FALSE(capture.finished());
	capture.request_stop();
	EXPECT_TRUE(capture.finished());
	capture.start(); // refused: nothing is published
	capture.join();
	EXPECT_EQ(ring.published(), 0);
}

TEST(CaptureThread, StopEndsAPacedStream)
{
	FrameRing ring(2, cv::Size(640, 480), CV_8UC3);
	CaptureOptions o;
	o.paced = true;
	CaptureThread capture(scene("synthetic:still"), ring, o, {});
	capture.start();
	while (ring.published() < 2)
		std::this_thread::sleep_for(1ms);
	capture.request_stop();
	capture.join();
	EXPECT_TRUE(capture.finished());
	EXPECT_LT(ring.published(), 30); // stopped long before the scene's end
}
