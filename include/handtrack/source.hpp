// Frame sources: where frames come from. URIs:
//   file:PATH                 any video OpenCV decodes
//   synthetic[:SCENE]         the built-in renderer (synthetic_scene.hpp)
//   v4l2:/dev/videoN[?OPTS]   a V4L2 camera (platform/v4l2_source.hpp)
//   libcamera:ID|INDEX        a libcamera camera (platform/libcamera_source.hpp)
//   replay:PATH               a handtrackd --record recording (recording.hpp)
#pragma once

#include "handtrack/synthetic_scene.hpp"

#include <opencv2/core.hpp>

#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

namespace handtrack
{

struct FrameInfo {
	std::int64_t sequence = 0;       // 0, 1, 2, ... in capture order
	std::int64_t timestamp_ns = 0;   // capture time on the steady clock (or the video's clock)
	std::optional<SceneTruth> truth; // exact ground truth, synthetic sources only
	bool device_timestamp = true;    // false: a camera gave no time, so the host stamped it
};

// What a live source has counted so far. Read from any thread.
struct SourceCounters {
	std::int64_t camera_dropped = 0;  // frames the device numbered but never delivered
	std::int64_t corrupt = 0;         // frames flagged bad or that did not convert, skipped
	std::int64_t host_timestamps = 0; // frames the device gave no timestamp for

	SourceCounters &operator+=(const SourceCounters &o)
	{
		camera_dropped += o.camera_dropped;
		corrupt += o.corrupt;
		host_timestamps += o.host_timestamps;
		return *this;
	}
};

// The same counters kept by a camera's capture thread and read by others (STATUS).
struct SharedSourceCounters {
	std::atomic<std::int64_t> camera_dropped{0}, corrupt{0}, host_timestamps{0};

	SourceCounters snapshot() const
	{
		SourceCounters c;
		c.camera_dropped = camera_dropped.load(std::memory_order_relaxed);
		c.corrupt = corrupt.load(std::memory_order_relaxed);
		c.host_timestamps = host_timestamps.load(std::memory_order_relaxed);
		return c;
	}
};

// What the profile or the daemon would like from a camera; a URI's own options win.
struct SourceHints {
	cv::Size size; // empty: the source's choice
	double fps = 0.0;
	int buffers = 0; // 0: the source's default
};

// The daemon's capture thread calls read in a loop and pushes each frame into its ring, so a
// camera source (issue 7) blocks in read until the device has a frame and stamps it with the
// device's own time. read writes into bgr's existing buffer when size and type already match
// (the ring's preallocated slots), so a steady stream allocates nothing.
class FrameSource
{
public:
	virtual ~FrameSource() = default;
	// Fills bgr (CV_8UC3) and info; false at the end of the stream.
	virtual bool read(cv::Mat &bgr, FrameInfo &info) = 0;
	// Whether the stream can be held up without losing frames: true for recordings and
	// generators, false for a camera, whose frames are lost if not taken in time.
	virtual bool can_wait() const { return true; }
	// After read returned false: true when the device failed or stopped delivering (worth
	// reopening), false at the stream's real end.
	virtual bool lost() const { return false; }
	// Why it was lost, for the SOURCE report.
	virtual std::string lost_reason() const { return {}; }
	// After read returned false and not lost(): why the stream ended before its real end (a
	// truncated recording), or empty.
	virtual std::string end_error() const { return {}; }
	// A replayed recording: its frames carry the times they were captured at, which the
	// daemon reports as they are and paces to, and it waits for the tracker, so that a replay
	// gives the reports of the run it recorded.
	virtual bool replays_recording() const { return false; }
	// After the last frame: back to the first, for --loop, and true; false if the source
	// cannot, and is opened again instead.
	virtual bool rewind() { return false; }
	// From another thread: make a blocked read return false soon (the daemon is stopping).
	virtual void interrupt() {}
	virtual SourceCounters counters() const { return {}; }
	virtual std::string describe() const = 0;
	virtual double fps() const = 0;
	virtual cv::Size size() const = 0;
	// Frames in the stream, or -1 when unknown or endless.
	virtual long frame_count() const = 0;
};

// Null (with *error naming the problem) for an unknown scheme, a file that
// does not open, or an unknown scene.
std::unique_ptr<FrameSource> open_source(std::string_view uri, std::string *error,
					 const SourceHints &hints = {});

// The first camera found (V4L2, then libcamera) as a source URI; empty when there is none.
std::string first_camera_uri();

// source's frames resized to size (INTER_AREA), for a profile's capture size on
// sources that cannot be asked for one (recordings, scenes). Allocates its
// scratch frame once; the source itself when size is already its own.
std::unique_ptr<FrameSource> resized_source(std::unique_ptr<FrameSource> source, cv::Size size);

} // namespace handtrack
