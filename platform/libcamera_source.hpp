// A libcamera camera as a FrameSource: libcamera:ID or libcamera:INDEX (in the camera manager's
// order), with the same options as v4l2: (?format=..&size=..&fps=..&buffers=..&timeout_ms=..).
//
// The camera is configured for the VideoRecording role, adjusted to the request (the same
// negotiation as V4L2: nearest size, then YUYV > NV12 > MJPEG > GREY > BGR > RGB), validated, and
// given buffers from a FrameBufferAllocator whose planes are mapped once at start. libcamera
// completes requests on its own thread; the handler only queues them, and read() converts the
// newest into the caller's frame (older ones are re-queued at once and counted as dropped) and
// re-queues it. Timestamps are the SensorTimestamp metadata (CLOCK_MONOTONIC).
#pragma once

#include "handtrack/source.hpp"

#include "v4l2_camera.hpp"

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace handtrack
{

// libcamera's pixel format (a DRM fourcc) as the V4L2 fourcc PixelConverter takes for the same
// memory layout; 0 when handtrack does not convert it. DRM names formats by a little-endian word,
// V4L2 by memory order, so DRM RGB888 (bytes B, G, R) is V4L2 BGR3.
std::uint32_t v4l2_fourcc_for_drm(std::uint32_t drm_fourcc);

// One camera's stream formats as the V4L2 negotiation sees them (sizes discrete, formats handtrack
// does not convert left out), so both back ends choose the same way.
struct LibcameraFormat {
	std::uint32_t drm_fourcc = 0;
	std::vector<cv::Size> sizes;
};
V4l2DeviceInfo negotiation_view(const std::string &id, const std::vector<LibcameraFormat> &formats);

// Which of the cameras (their ids, in manager order) "libcamera:TEXT" means: an exact id, or a
// decimal index. -1 with *error listing the cameras otherwise.
int select_camera(const std::vector<std::string> &ids, std::string_view text, std::string *error);

std::unique_ptr<FrameSource> open_libcamera_source(std::string_view text, const SourceHints &hints,
						   std::string *error);

// The cameras libcamera finds, one line each ("ID: model, formats"), for --list-devices.
std::vector<std::string> list_libcamera_cameras();

// The first libcamera camera as a URI; empty if none.
std::string first_libcamera_uri();

// handtrackd maps libcamera (with GnuTLS, LTTng, libdw and more, 5 MB of its resident set) only
// for a libcamera: source or a camera search: the three functions above come from a plugin,
// libcamera_source.so (platform/libcamera_source_plugin.cpp), through
// platform/libcamera_source_loader.cpp, which defines them in the executable. Its one entry
// point, found by name with dlsym, gives them; no exception crosses it.
struct LibcameraEntries {
	FrameSource *(*open)(std::string_view text, const SourceHints &hints, std::string *error);
	std::vector<std::string> (*list)();
	std::string (*first)();
};
using LibcameraEntry = const LibcameraEntries *();
inline constexpr const char *kLibcameraEntry = "handtrack_libcamera_source";

} // namespace handtrack
