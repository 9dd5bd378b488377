#include "handtrack/data_files.hpp"

#include <filesystem>
#include <system_error>

namespace handtrack
{

std::filesystem::path executable_dir()
{
	std::error_code ec;
	const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
	return ec ? std::filesystem::path() : exe.parent_path();
}

std::string shipped_file(const std::string &relative, const std::string &source_tree_path)
{
	const std::filesystem::path dir = executable_dir();
	if (!dir.empty()) {
		std::error_code ec;
		const std::filesystem::path installed =
			dir.parent_path() / "share" / "handtrack" / relative;
		if (std::filesystem::exists(installed, ec))
			return installed.string();
	}
	return source_tree_path;
}

} // namespace handtrack
