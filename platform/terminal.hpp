// Progress on long runs: a single rewritten line, only when stderr is a terminal.
#pragma once

#include <string>

namespace handtrack
{

bool stderr_is_terminal();

class Progress
{
public:
	explicit Progress(bool enabled);
	~Progress();
	void update(const std::string &text);
	void done();

private:
	bool enabled_;
	bool dirty_ = false;
};

} // namespace handtrack
