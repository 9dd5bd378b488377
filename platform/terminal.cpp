#include "terminal.hpp"

#include <cstdio>
#include <unistd.h>

namespace handtrack
{

bool stderr_is_terminal()
{
	return isatty(STDERR_FILENO) == 1;
}

Progress::Progress(bool enabled) : enabled_(enabled) {}
Progress::~Progress()
{
	done();
}

void Progress::update(const std::string &text)
{
	if (!enabled_)
		return;
	std::fprintf(stderr, "\r\033[K%s", text.c_str());
	std::fflush(stderr);
	dirty_ = true;
}

void Progress::done()
{
	if (enabled_ && dirty_) {
		std::fprintf(stderr, "\r\033[K");
		std::fflush(stderr);
	}
	dirty_ = false;
}

} // namespace handtrack
