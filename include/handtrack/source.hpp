// Frame sources: where frames come from. URIs:
//   file:PATH            any video OpenCV decodes
//   synthetic[:SCENE]    the built-in renderer (synthetic_scene.hpp)
#pragma once

#include "handtrack/synthetic_scene.hpp"

#include <opencv2/core.hpp>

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
};

class FrameSource
{
public:
	virtual ~FrameSource() = default;
	// Fills bgr (CV_8UC3) and info; false at the end of the stream.
	virtual bool read(cv::Mat &bgr, FrameInfo &info) = 0;
	virtual std::string describe() const = 0;
	virtual double fps() const = 0;
	virtual cv::Size size() const = 0;
	// Frames in the stream, or -1 when unknown or endless.
	virtual long frame_count() const = 0;
};

// Null (with *error naming the problem) for an unknown scheme, a file that
// does not open, or an unknown scene.
std::unique_ptr<FrameSource> open_source(std::string_view uri, std::string *error);

} // namespace handtrack
