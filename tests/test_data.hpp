// The real data for tests and benchmarks: where it is, and skin masks from the eval clips:
// every clip (in name order), resized, thresholded for skin hues in HSV (a plain stand-in
// for the skin model that gives masks with the tracker's kind of blobs and speckle).
#pragma once

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace handtrack::test
{

// The shared data folder: $HANDTRACK_DATA, else ../shared/data beside the source tree.
inline std::filesystem::path data_dir()
{
	if (const char *env = std::getenv("HANDTRACK_DATA"))
		return env;
	return std::filesystem::path(HANDTRACK_SOURCE_DIR) / "../shared/data";
}

// True when the tests run slowed down: under emulation (qemu-user: CMakeLists.txt sets
// HANDTRACK_EMULATED=1 for cross builds) or ThreadSanitizer (scripts/tsan sets it), where
// everything takes 5 to 70 times longer: tests on large data may take less of it there, and
// waits for a process may be longer, but no assertion changes.
inline bool emulated()
{
	const char *env = std::getenv("HANDTRACK_EMULATED");
	return env != nullptr && *env != '\0' && std::string(env) != "0";
}

// A wait's limit, stretched under emulation.
template <class Duration> Duration emulation_scaled(Duration d)
{
	return emulated() ? d * 10 : d;
}

inline cv::Mat skin_mask_by_hue(const cv::Mat &bgr)
{
	cv::Mat hsv, mask;
	cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
	cv::inRange(hsv, cv::Scalar(0, 40, 60), cv::Scalar(25, 200, 255), mask);
	return mask;
}

// Calls use(clip name, frame index, frame) for each of frames (ascending) of every eval
// clip; nothing when the data is absent.
inline void
for_eval_frames(const std::vector<int> &frames,
		const std::function<void(const std::string &, int, const cv::Mat &)> &use)
{
	const std::filesystem::path clips = data_dir() / "eval/clips";
	if (!std::filesystem::is_directory(clips) || frames.empty())
		return;
	std::vector<std::filesystem::path> files;
	for (const auto &e : std::filesystem::directory_iterator(clips))
		if (e.path().extension() == ".mp4")
			files.push_back(e.path());
	std::sort(files.begin(), files.end());
	for (const auto &f : files) {
		cv::VideoCapture in(f.string());
		cv::Mat frame;
		for (int i = 0; i <= frames.back() && in.read(frame); ++i)
			if (std::find(frames.begin(), frames.end(), i) != frames.end())
				use(f.stem().string(), i, frame);
	}
}

// OpenCV's one-thread order; restores the thread count after.
class OneThread
{
public:
	OneThread() : threads_(cv::getNumThreads()) { cv::setNumThreads(1); }
	~OneThread() { cv::setNumThreads(threads_); }

private:
	int threads_;
};

} // namespace handtrack::test
