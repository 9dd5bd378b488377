// Plain data that flows between the pipeline stages and out to clients.
#pragma once

#include <opencv2/core.hpp>

#include <array>
#include <cstdint>
#include <optional>

namespace handtrack
{

// The thesis' hypothesis h = (cx, cy, alpha, beta, theta): centre, semi-axes
// (alpha >= beta) and orientation of the major axis in radians, image
// coordinates (x right, y down).
struct Ellipse {
	double cx = 0.0;
	double cy = 0.0;
	double alpha = 0.0;
	double beta = 0.0;
	double theta = 0.0;
};

// The signer's own hands. RIGHT usually appears on the image's left.
enum class Side : int { Right = 0, Left = 1 };
constexpr std::array<Side, 2> kSides{Side::Right, Side::Left};
constexpr int index(Side s)
{
	return static_cast<int>(s);
}
constexpr Side other(Side s)
{
	return s == Side::Right ? Side::Left : Side::Right;
}
const char *side_name(Side s);

enum class HandState : int {
	Lost = 0,     // no hypothesis, or no cluster supports it
	Tracked = 1,  // the hypothesis owns a cluster of its own
	Occluded = 2, // it shares its cluster with the other hand
};
const char *state_name(HandState s);

// How the learning phase (DTL) decided a hand this frame, if it did.
enum class HandEvent : int {
	None = 0,
	Voted = 1,      // its prediction met several clusters; the features' vote chose one
	Reacquired = 2, // it was lost; its feature database found it again
};
const char *event_name(HandEvent e); // "none", "voted", "reacquired"

struct HandEstimate {
	HandState state = HandState::Lost;
	HandEvent event = HandEvent::None;
	bool has_position = false; // false until the hand was first found
	Ellipse ellipse;           // last known ellipse (held while lost)
	double confidence = 0.0;   // 0..1
	int pixels = 0;            // pixels assigned this frame
};

struct FrameResult {
	std::int64_t frame = 0;
	std::array<HandEstimate, 2> hands; // indexed by index(Side)
	std::optional<cv::Rect> face;      // the face the skin model used, if any
	bool face_detected_this_frame = false;
	int clusters = 0; // clusters that survived the filters
	bool repaired = false;

	const HandEstimate &hand(Side s) const { return hands[index(s)]; }
	HandEstimate &hand(Side s) { return hands[index(s)]; }
};

} // namespace handtrack
