// Runs a whole source through a fresh Tracker and collects each frame's
// hand positions: the step between a clip and its score.
#pragma once

#include "handtrack/config.hpp"
#include "handtrack/source.hpp"
#include "handtrack/tracker.hpp"
#include "handtrack/types.hpp"

#include <array>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace handtrack
{

using FramePositions = std::array<std::optional<cv::Point2d>, 2>;

struct ClipRun {
	std::vector<FramePositions> positions; // per frame, by index(Side)
	std::vector<FrameResult> results;
	std::vector<SceneTruth> truth; // synthetic sources only
	int faces_detected = 0;
	TrackerStats stats; // what tracking the source cost
};

// on_frame(i, total) is called after each frame (total = -1 when unknown).
// debug_dir: when not empty, writes an overlay PNG per frame there.
bool run_source(const Config &config, const std::string &uri, ClipRun &out, std::string *error,
		const std::function<void(long, long)> &on_frame = {},
		const std::string &debug_dir = {});

// The overlay a person checks: skin mask tinted, clusters, ellipses, labels.
void draw_overlay(const cv::Mat &frame, const cv::Mat &skin, const FrameResult &r,
		  const std::optional<SceneTruth> &truth, cv::Mat &out);

} // namespace handtrack
