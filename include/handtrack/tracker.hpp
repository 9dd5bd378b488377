// The tracking pipeline (configuration T): face -> skin model -> background
// subtraction -> foreground-skin -> clusters -> association -> hands, with
// the stationary-hand repair. One frame in, one FrameResult out.
#pragma once

#include "handtrack/config.hpp"
#include "handtrack/types.hpp"

#include <opencv2/core.hpp>

#include <memory>
#include <string>

namespace handtrack
{

// Intermediate images of the last frame, for tests and the overlay.
struct TrackerDebug {
	cv::Mat frame; // at processing size
	cv::Mat skin_prob, skin, foreground, fg_skin, labels;
};

class Tracker
{
public:
	// Returns null (with *error) when a stage cannot start (missing cascade).
	static std::unique_ptr<Tracker> create(const Config &config, std::string *error);
	~Tracker();

	// bgr: CV_8UC3 frame. Positions in the result are in this frame's pixels.
	FrameResult process(const cv::Mat &bgr);
	const TrackerDebug &debug() const;
	const Config &config() const;
	void reset();

private:
	Tracker();
	struct Impl;
	std::unique_ptr<Impl> impl_;
};

} // namespace handtrack
