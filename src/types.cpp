#include "handtrack/types.hpp"

namespace handtrack
{

const char *side_name(Side s)
{
	return s == Side::Right ? "right" : "left";
}

const char *event_name(HandEvent e)
{
	switch (e) {
	case HandEvent::Voted:
		return "voted";
	case HandEvent::Reacquired:
		return "reacquired";
	case HandEvent::None:
		break;
	}
	return "none";
}

const char *state_name(HandState s)
{
	switch (s) {
	case HandState::Tracked:
		return "tracked";
	case HandState::Occluded:
		return "occluded";
	case HandState::Lost:
		break;
	}
	return "lost";
}

} // namespace handtrack
