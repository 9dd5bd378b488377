// A V4L2 capture device: discovery (QUERYCAP and the format, size and interval enumerations),
// negotiation to what the profile asks for, and MMAP streaming (poll, DQBUF, QBUF).
//
// Inputs: a device path, a V4l2Request, a V4l2Io (the kernel, or a fake in tests). Outputs: one
// V4l2Frame at a time, a view of a driver buffer that stays valid until release(). State: the
// open descriptor, the mapped buffers, the last sequence number. Cost: one poll and one DQBUF per
// frame; nothing is allocated after start().
#pragma once

#include "v4l2_io.hpp"

#include <opencv2/core.hpp>

#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

namespace handtrack
{

// "YUYV" -> its V4L2 fourcc, and back; 0 / "" when not four printable characters.
std::uint32_t fourcc_from_string(const std::string &s);
std::string fourcc_to_string(std::uint32_t fourcc);

// The pixel formats handtrack converts, in order of preference: YUYV, NV12, MJPEG, then GREY,
// BGR3, RGB3.
const std::vector<std::uint32_t> &supported_fourccs();

struct V4l2SizeInfo {
	cv::Size size;
	// Discrete frame rates the driver lists for this size (frames per second), may be empty.
	std::vector<double> rates;
};

struct V4l2FormatInfo {
	std::uint32_t fourcc = 0;
	std::string description;
	// Discrete sizes, or, for a stepwise or continuous range, its smallest and largest size
	// with step set.
	std::vector<V4l2SizeInfo> sizes;
	bool stepwise = false;
	cv::Size step{1, 1};
};

struct V4l2DeviceInfo {
	std::string path, driver, card, bus;
	bool capture = false;   // single-planar video capture
	bool streaming = false; // streaming I/O (MMAP)
	std::vector<V4l2FormatInfo> formats;
};

// What the user or the profile asks for; empty or 0 fields leave the choice to negotiation.
struct V4l2Request {
	std::uint32_t fourcc = 0;
	cv::Size size;    // default 640x480
	double fps = 0.0; // default 30
	int buffers = 4;
};

struct V4l2Choice {
	std::uint32_t fourcc = 0;
	cv::Size size;
	double fps = 0.0; // 0 when the driver lists no rate for the size
};

// QUERYCAP and the enumerations on an open descriptor. False with *error on a failed QUERYCAP.
bool query_device(V4l2Io &io, int fd, const std::string &path, V4l2DeviceInfo &info,
		  std::string *error);

// The format, size and rate to ask for: the size nearest the requested one (sum of the width
// and height differences; a range is clamped and stepped), then the most preferred format among
// those sizes, then the listed rate nearest the requested one. A requested format narrows the
// formats to it. False with *error naming what the device offers when nothing fits.
bool choose_format(const V4l2DeviceInfo &info, const V4l2Request &request, V4l2Choice &choice,
		   std::string *error);

struct V4l2Frame {
	const std::uint8_t *data = nullptr;
	std::size_t bytes = 0; // bytesused
	std::uint32_t index = 0;
	std::uint32_t sequence = 0;
	std::int64_t timestamp_ns = 0; // CLOCK_MONOTONIC (the steady clock), or when dequeued
	bool driver_timestamp = false; // false: the driver gave no monotonic time
};

class V4l2Camera
{
public:
	enum class Next {
		Frame,   // *frame is valid until release()
		Corrupt, // the driver flagged the buffer as bad; it was re-queued and counted
		Timeout, // no frame within the timeout
		Stopped, // interrupt() was called
		Lost,    // the device failed (ENODEV, EIO, ...); error() says how
	};

	explicit V4l2Camera(V4l2Io &io = system_v4l2_io()) : io_(io) {}
	~V4l2Camera();
	V4l2Camera(const V4l2Camera &) = delete;
	V4l2Camera &operator=(const V4l2Camera &) = delete;

	// Opens, negotiates, maps request.buffers buffers (fewer than 2 granted is an error), and
	// starts streaming. False with *error naming the device and the cause.
	bool start(const std::string &path, const V4l2Request &request, std::string *error);
	void stop();

	// Waits up to timeout_ms for the next frame. EINTR and EAGAIN are retried within it.
	Next next(V4l2Frame &frame, int timeout_ms);
	// Gives the frame's buffer back to the driver; false (and the camera lost) if it fails.
	bool release(const V4l2Frame &frame);
	// From any thread: makes a waiting next() return Stopped within a poll slice.
	void interrupt() { interrupted_.store(true, std::memory_order_relaxed); }

	const V4l2DeviceInfo &device() const { return info_; }
	std::uint32_t fourcc() const { return fourcc_; }
	cv::Size size() const { return size_; }
	std::uint32_t bytes_per_line() const { return bytes_per_line_; }
	std::uint32_t image_bytes() const { return image_bytes_; }
	double fps() const { return fps_; }
	int buffer_count() const { return int(buffers_.size()); }
	// Frames the camera numbered but never delivered (gaps in the buffer sequence).
	std::int64_t camera_dropped() const { return camera_dropped_; }
	std::int64_t corrupt() const { return corrupt_; }
	const std::string &error() const { return error_; }

private:
	bool fail(const std::string &what, int err, std::string *error);
	Next lose(const std::string &what, int err);

	struct Buffer {
		void *address = nullptr;
		std::size_t length = 0;
	};

	V4l2Io &io_;
	int fd_ = -1;
	bool streaming_ = false;
	V4l2DeviceInfo info_;
	std::vector<Buffer> buffers_;
	std::uint32_t fourcc_ = 0;
	cv::Size size_;
	std::uint32_t bytes_per_line_ = 0, image_bytes_ = 0;
	double fps_ = 0.0;
	bool have_sequence_ = false;
	std::uint32_t last_sequence_ = 0;
	std::int64_t camera_dropped_ = 0, corrupt_ = 0;
	std::string error_;
	std::atomic<bool> interrupted_{false};
};

// The V4L2 capture nodes under /dev (video0, video1, ... in number order), described; nodes that
// cannot be opened or are no capture devices are left out.
std::vector<V4l2DeviceInfo> list_v4l2_devices(V4l2Io &io = system_v4l2_io());

} // namespace handtrack
