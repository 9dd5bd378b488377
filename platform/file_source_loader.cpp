// handtrackd's open_file_source: the file: source from its plugin, loaded on first use.
//
// Linked into handtrackd only (CMakeLists.txt): its definition of open_file_source is an object
// of the executable, so the static library's own (src/file_source.cpp, which needs videoio) is
// never taken from the archive, and the daemon does not map videoio, imgcodecs and the codec
// libraries behind them (some 60 MB resident) unless it reads a file.
#include "handtrack/file_source.hpp"

#include "plugin_loader.hpp"

namespace handtrack
{

std::unique_ptr<FrameSource> open_file_source(const std::string &path, std::string *error)
{
	std::string why;
	auto *entry = reinterpret_cast<OpenFileSourceEntry *>(
		plugin_symbol("file_source.so", kFileSourceEntry, &why));
	if (!entry) {
		if (error)
			*error = "file source: " + why;
		return nullptr;
	}
	return std::unique_ptr<FrameSource>(entry(path.c_str(), error));
}

} // namespace handtrack
