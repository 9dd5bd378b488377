// The libcamera: source as a plugin for handtrackd (platform/libcamera_source_loader.cpp loads
// it), so that the daemon maps libcamera and the libraries behind it only when it uses a camera.
#include "libcamera_source.hpp"

#include <exception>
#include <type_traits>

namespace
{

handtrack::FrameSource *open(std::string_view text, const handtrack::SourceHints &hints,
			     std::string *error)
{
	try {
		return handtrack::open_libcamera_source(text, hints, error).release();
	} catch (const std::exception &e) {
		if (error)
			*error = std::string("libcamera:") + std::string(text) + ": " + e.what();
		return nullptr;
	}
}

std::vector<std::string> list()
{
	try {
		return handtrack::list_libcamera_cameras();
	} catch (const std::exception &) {
		return {};
	}
}

std::string first()
{
	try {
		return handtrack::first_libcamera_uri();
	} catch (const std::exception &) {
		return {};
	}
}

} // namespace

extern "C" __attribute__((visibility("default"))) const handtrack::LibcameraEntries *
handtrack_libcamera_source()
{
	static const handtrack::LibcameraEntries entries{open, list, first};
	return &entries;
}

static_assert(std::is_same_v<decltype(handtrack_libcamera_source), handtrack::LibcameraEntry>);
