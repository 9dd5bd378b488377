#include "plugin_loader.hpp"

#include "handtrack/data_files.hpp"

#include <filesystem>
#include <map>
#include <mutex>

#include <dlfcn.h>

namespace handtrack
{

namespace
{

std::string plugin_path(const std::string &file)
{
	const std::filesystem::path found = executable_dir();
	const std::filesystem::path dir = found.empty() ? std::filesystem::path(".") : found;
	return (dir / HANDTRACK_PLUGIN_DIR / file).lexically_normal().string();
}

} // namespace

void *plugin_symbol(const std::string &file, const char *symbol, std::string *error)
{
	struct Loaded {
		void *handle = nullptr;
		std::string error;
	};
	static std::mutex mutex;
	static std::map<std::string, Loaded> loaded;
	std::lock_guard<std::mutex> lock(mutex);
	auto [at, first] = loaded.try_emplace(file);
	Loaded &plugin = at->second;
	if (first) {
		const std::string path = plugin_path(file);
		plugin.handle = ::dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
		if (!plugin.handle) {
			const char *why = ::dlerror();
			plugin.error = "cannot load its plugin: " + std::string(why ? why : path);
		}
	}
	if (!plugin.handle) {
		if (error)
			*error = plugin.error;
		return nullptr;
	}
	void *found = ::dlsym(plugin.handle, symbol);
	if (!found && error)
		*error = plugin_path(file) + " has no " + symbol;
	return found;
}

} // namespace handtrack
