// Deployment profiles: the budget of one board class (capture size and rate,
// memory cap, mode, ring and threads), read from profiles/profiles.json.
// `handtrackd --profile NAME` applies one; `handtrack bench --profile NAME`
// checks its budget.
#pragma once

#include "handtrack/config.hpp"

#include <opencv2/core.hpp>

#include <string>
#include <vector>

namespace handtrack
{

struct Profile {
	std::string name;
	std::string board; // the board class it targets
	cv::Size size;     // capture size
	double fps = 30.0; // target frame rate: the per-frame budget is 1000 / fps ms
	int memory_mb = 0; // peak resident set allowed
	Mode mode = Mode::DTL;
	int ring_slots = 4;
	int threads = 2;        // OpenCV worker threads
	int camera_buffers = 4; // V4L2/libcamera driver buffers (optional key, 2..32)
	// Parameters set by the profile ("KEY=VALUE", as --set), before the user's own.
	std::vector<std::string> sets;
};

// The shipped file (the source tree's, or the installed copy).
std::string default_profiles_path();

// Reads every profile of the file; false with *error naming the file, the
// profile and the key that is wrong.
bool load_profiles(const std::string &path, std::vector<Profile> &out, std::string *error);
// The named profile of the file; false with *error listing the names there are.
bool find_profile(const std::string &path, const std::string &name, Profile &out,
		  std::string *error);

// "640x480" -> 640 x 480; false for anything else (both sides 16..8192).
bool parse_size(const std::string &text, cv::Size &out);

} // namespace handtrack
