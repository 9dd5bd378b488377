// handtrackd's open_file_source: the file: source from its plugin, loaded on first use.
//
// Linked into handtrackd only (CMakeLists.txt): its definition of open_file_source is an object
// of the executable, so the static library's own (src/file_source.cpp, which needs videoio) is
// never taken from the archive, and the daemon does not map videoio, imgcodecs and the codec
// libraries behind them (some 60 MB resident) unless it reads a file.
#include "handtrack/data_files.hpp"
#include "handtrack/file_source.hpp"

#include <filesystem>
#include <mutex>

#include <dlfcn.h>

namespace handtrack
{

namespace
{

// Where the plugin is, from the running executable: HANDTRACK_PLUGIN_DIR is the same relative
// path from the binary's folder in the build tree and in the installed tree (CMakeLists.txt).
std::string plugin_path()
{
	const std::filesystem::path found = executable_dir();
	const std::filesystem::path dir = found.empty() ? std::filesystem::path(".") : found;
	return (dir / HANDTRACK_PLUGIN_DIR / "file_source.so").lexically_normal().string();
}

} // namespace

std::unique_ptr<FrameSource> open_file_source(const std::string &path, std::string *error)
{
	static std::once_flag once;
	static OpenFileSourceEntry *entry = nullptr;
	static std::string load_error;
	std::call_once(once, [] {
		const std::string plugin = plugin_path();
		// Never closed: the sources it makes run its code until the daemon exits.
		void *handle = ::dlopen(plugin.c_str(), RTLD_NOW | RTLD_LOCAL);
		if (!handle) {
			const char *why = ::dlerror();
			load_error = "file source: cannot load its plugin: " +
				     std::string(why ? why : plugin);
			return;
		}
		entry = reinterpret_cast<OpenFileSourceEntry *>(::dlsym(handle, kFileSourceEntry));
		if (!entry)
			load_error = "file source: " + plugin + " has no " + kFileSourceEntry;
	});
	if (!entry) {
		if (error)
			*error = load_error;
		return nullptr;
	}
	return std::unique_ptr<FrameSource>(entry(path.c_str(), error));
}

} // namespace handtrack
