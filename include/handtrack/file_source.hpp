// The file: source, any video OpenCV's videoio decodes. It is apart from source.cpp because
// videoio (with the imgcodecs it needs) maps some 60 MB of codec libraries into a process
// (GDAL, GDCM, FFmpeg, poppler, ...): the tools link src/file_source.cpp, while handtrackd
// loads it as a plugin (platform/file_source_loader.cpp) only when it is given a file: source.
#pragma once

#include "handtrack/source.hpp"

#include <memory>
#include <string>

namespace handtrack
{

// Null, with *error naming the file and the problem, when it does not exist or does not decode.
std::unique_ptr<FrameSource> open_file_source(const std::string &path, std::string *error);

// The plugin's one entry point (src/file_source_plugin.cpp), found by name with dlsym: the
// source, released to the caller, or null with *error set.
using OpenFileSourceEntry = FrameSource *(const char *path, std::string *error);
inline constexpr const char *kFileSourceEntry = "handtrack_open_file_source";

} // namespace handtrack
