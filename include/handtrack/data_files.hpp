// Where the files handtrack ships (the hand detector model, the profiles) are found: beside an
// installed binary (PREFIX/bin/handtrackd -> PREFIX/share/handtrack/...), else in the source tree
// the binary was built from, so a build tree needs no install step.
#pragma once

#include <filesystem>
#include <string>

namespace handtrack
{

// The folder of the running executable (from /proc/self/exe); empty when it cannot be read.
std::filesystem::path executable_dir();

// relative is the file's path under share/handtrack, such as "profiles/profiles.json";
// source_tree_path is its path in the source tree.
std::string shipped_file(const std::string &relative, const std::string &source_tree_path);

} // namespace handtrack
