// handtrackd's plugins (lib/handtrack/*.so): parts whose libraries would be mapped into the
// daemon for nothing when they are not used. The file: source (OpenCV's videoio and the codecs
// behind it) and the libcamera: source (libcamera with GnuTLS, LTTng and the rest) are
// loaded on first use, from the same path relative to the binary in the build and installed
// trees (HANDTRACK_PLUGIN_DIR, CMakeLists.txt).
#pragma once

#include <string>

namespace handtrack
{

// The symbol of plugin FILE (e.g. "file_source.so"), loading it on the first call; null with
// *error saying why. A plugin, once loaded, stays: the objects it made run its code until exit.
void *plugin_symbol(const std::string &file, const char *symbol, std::string *error);

} // namespace handtrack
