#include "handtrack/data_files.hpp"

#include <filesystem>
#include <system_error>

namespace handtrack
{

std::string shipped_file(const std::string &relative, const std::string &source_tree_path)
{
	std::error_code ec;
	const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
	if (!ec) {
		const std::filesystem::path installed =
			exe.parent_path().parent_path() / "share" / "handtrack" / relative;
		if (std::filesystem::exists(installed, ec))
			return installed.string();
	}
	return source_tree_path;
}

} // namespace handtrack
