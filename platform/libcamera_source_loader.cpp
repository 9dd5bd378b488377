// handtrackd's libcamera functions (libcamera_source.hpp), from the plugin, loaded on first
// use. Linked into handtrackd only (CMakeLists.txt): these definitions are objects of the
// executable, so platform/libcamera_source.cpp is never taken from the static library and
// --as-needed leaves libcamera out of the daemon's NEEDED list.
#include "libcamera_source.hpp"

#include "plugin_loader.hpp"

namespace handtrack
{

namespace
{

const LibcameraEntries *entries(std::string *error)
{
	auto *entry = reinterpret_cast<LibcameraEntry *>(
		plugin_symbol("libcamera_source.so", kLibcameraEntry, error));
	return entry ? entry() : nullptr;
}

} // namespace

std::unique_ptr<FrameSource> open_libcamera_source(std::string_view text, const SourceHints &hints,
						   std::string *error)
{
	std::string why;
	const LibcameraEntries *e = entries(&why);
	if (!e) {
		if (error)
			*error = "libcamera source: " + why;
		return nullptr;
	}
	return std::unique_ptr<FrameSource>(e->open(text, hints, error));
}

std::vector<std::string> list_libcamera_cameras()
{
	const LibcameraEntries *e = entries(nullptr);
	return e ? e->list() : std::vector<std::string>{};
}

std::string first_libcamera_uri()
{
	const LibcameraEntries *e = entries(nullptr);
	return e ? e->first() : std::string{};
}

} // namespace handtrack
