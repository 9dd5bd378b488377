// The evaluation report: Markdown with PNG plots (estimated against
// reference trajectories per clip, lambda per clip), drawn with OpenCV.
#pragma once

#include "handtrack/evaluation.hpp"

#include <string>
#include <vector>

namespace handtrack
{

struct ReportMeta {
	std::string mode;   // "T"
	std::string preset; // "thesis" / "default"
	std::string clips_dir;
};

// Writes DIR/report.md, DIR/lambda.png and DIR/NAME_trajectory.png per clip.
// False (with *error) if the directory cannot be created or a file written.
bool write_report(const std::string &dir, const ReportMeta &meta,
		  const std::vector<ClipScore> &clips, const OverallScore &overall,
		  std::string *error);

} // namespace handtrack
