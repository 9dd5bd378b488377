// The V4L2 camera as a FrameSource: v4l2:/dev/videoN[?format=YUYV&size=640x480&fps=30&buffers=4
// &timeout_ms=2000]. Options left out come from the profile (SourceHints), then from
// negotiation (v4l2_camera.hpp).
//
// A read blocks until the device has a frame and converts it into the caller's frame (the ring's
// slot). A buffer the driver flags as bad, or data that does not convert, is counted as corrupt
// and skipped. A device that fails (ENODEV, EIO) or delivers nothing within the timeout ends the
// read with lost() true; the capture thread then reopens it with backoff.
#pragma once

#include "handtrack/source.hpp"

#include "v4l2_camera.hpp"

#include <memory>
#include <string>
#include <string_view>

namespace handtrack
{

struct V4l2Uri {
	std::string path;
	V4l2Request request;
	int timeout_ms = 0; // 0: the larger of 2 s and five frame periods
};

// The part after "v4l2:". False with *error naming the bad option or value.
bool parse_v4l2_uri(std::string_view text, V4l2Uri &uri, std::string *error);
// The same, with what the text leaves out (size, fps, buffers) taken from hints; libcamera: URIs
// have the same options.
bool parse_camera_uri(std::string_view text, const SourceHints &hints, V4l2Uri &uri,
		      std::string *error);

// Null with *error when the device cannot be opened or negotiated.
std::unique_ptr<FrameSource> open_v4l2_source(std::string_view text, const SourceHints &hints,
					      std::string *error, V4l2Io &io = system_v4l2_io());

// The first V4L2 capture device with a format handtrack converts, as a URI; empty if none.
std::string first_v4l2_uri(V4l2Io &io = system_v4l2_io());

} // namespace handtrack
