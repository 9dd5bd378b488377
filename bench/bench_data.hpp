// Where the benchmarks find the shared real data (../shared/data/README.md).
#pragma once

#include <cstdlib>
#include <filesystem>

namespace handtrack::bench
{

// The eval clip ppl_sgb_example (640x480): under $HANDTRACK_DATA, else beside the source
// tree whatever the working directory, else ../shared/data from it.
inline std::filesystem::path example_clip()
{
	const std::filesystem::path clip = "eval/clips/ppl_sgb_example.mp4";
	if (const char *env = std::getenv("HANDTRACK_DATA"))
		return std::filesystem::path(env) / clip;
	const std::filesystem::path beside =
		std::filesystem::path(__FILE__).parent_path() / "../../shared/data" / clip;
	if (std::filesystem::exists(beside))
		return beside;
	return std::filesystem::path("../shared/data") / clip;
}

} // namespace handtrack::bench
