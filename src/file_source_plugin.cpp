// The file: source as a plugin for handtrackd (platform/file_source_loader.cpp loads it), so
// that the daemon maps OpenCV's videoio and its codec libraries only when it reads a file.
#include "handtrack/file_source.hpp"

#include <exception>
#include <type_traits>

extern "C" __attribute__((visibility("default"))) handtrack::FrameSource *
handtrack_open_file_source(const char *path, std::string *error)
{
	try {
		return handtrack::open_file_source(path, error).release();
	} catch (const std::exception &e) {
		// No exception crosses into the loader: OpenCV's backends may throw on odd files.
		if (error)
			*error = std::string("file source: '") + path + "': " + e.what();
		return nullptr;
	}
}

static_assert(std::is_same_v<decltype(handtrack_open_file_source), handtrack::OpenFileSourceEntry>);
