// A deterministic renderer of a signer facing the camera: textured
// background, torso, neck, a face the Viola-Jones cascade finds, and two
// skin-textured hands, with exact per-frame ground truth. Each scene
// stresses one part of the method.
#pragma once

#include <opencv2/core.hpp>

#include <array>

#include <string>
#include <string_view>
#include <vector>

namespace handtrack
{

struct HandTruth {
	// Centroid of the hand's full drawn shape (palm + fingers, not the sleeve), in pixels,
	// including any part hidden by the other hand or cut by the frame edge, so it stays
	// continuous through occlusions. While the hand is unoccluded and inside the frame it
	// is exactly the centroid of its skin pixels.
	cv::Point2d centre;
	bool visible = false; // false when fully hidden (by the other hand, or out of frame)
	double occluded_fraction = 0.0; // part of the hand hidden by the other hand
};

struct SceneTruth {
	HandTruth right, left; // the signer's own hands (RIGHT is on the image's left)
	cv::Rect face;
	bool face_frontal = true; // false while the face is turned away
};

struct SceneInfo {
	std::string name;
	std::string description;
};

class SyntheticScene
{
public:
	// The scenes this renderer knows. The "rwth" entry says where its trajectory comes from
	// ($HANDTRACK_DATA, else ../shared/data from the working directory, else the source tree
	// when HANDTRACK_SOURCE_DIR is defined) or that the file was absent and a built-in
	// fallback is used; it is decided at the first call.
	static const std::vector<SceneInfo> &scenes();
	// False (with *error listing the valid names) for an unknown scene.
	static bool exists(std::string_view name, std::string *error);

	// Throws std::invalid_argument for an unknown name (use exists() to check first) or a
	// size smaller than 64x48. The scene is laid out for 640x480 and scaled uniformly to
	// size, centred; "rwth" reads its trajectory here (see scenes() for where from).
	SyntheticScene(std::string_view name, cv::Size size = {640, 480});
	const std::string &name() const { return name_; }
	cv::Size size() const { return size_; }
	int frame_count() const { return frames_; }
	double fps() const { return 30.0; }

	// Renders frame index into bgr (CV_8UC3, size()) and fills truth.
	// Deterministic: the same index always gives the same pixels, in any order, from any
	// instance. Throws std::out_of_range unless 0 <= index < frame_count().
	void render(int index, cv::Mat &bgr, SceneTruth &truth) const;
	// The frame-sized masks a frame is drawn with (the sleeves, the hands, what shows of
	// the band), kept by a caller that renders frame after frame (the synthetic source):
	// made afresh, each would be mapped and faulted in again on every frame.
	struct Buffers {
		cv::Mat shown, band, cloth, cuff, cover, hidden;
		std::array<cv::Mat, 2> sleeves, hands;
	};
	// render(), the same pixels and truth, drawn in buffers that keep their memory.
	void render(int index, cv::Mat &bgr, SceneTruth &truth, Buffers &buffers) const;
	// The pixels of the right hand's wristband that frame index shows (CV_8U, size(), 255
	// on the band; the parts under the palm or outside the frame excluded). All zero in
	// every scene but "wristband". Renders the frame to find them, so it is as slow as
	// render(). Throws std::out_of_range as render() does.
	cv::Mat band_mask(int index) const;

private:
	enum class Kind {
		Basic,
		Crossing,
		Occlusion,
		Still,
		Distractor,
		Illumination,
		FaceTurn,
		Rwth,
		Wristband
	};
	enum class HeadView { Frontal, Profile, Back };
	struct HandPose;  // defined in synthetic_scene.cpp
	struct FramePlan; // everything that moves in one frame, from the index alone

	FramePlan plan(int index) const;
	// render() and band_mask(): band, when not null, receives the visible band pixels.
	void draw_frame(int index, cv::Mat &bgr, SceneTruth &truth, cv::Mat *band,
			Buffers &buffers) const;
	void render_backgrounds();
	cv::Point2d to_pixels(cv::Point2d design) const { return origin_ + design * scale_; }

	std::string name_;
	cv::Size size_;
	int frames_ = 0;
	Kind kind_ = Kind::Basic;
	double scale_ = 1.0; // pixels per unit of the 640x480 design space
	cv::Point2d origin_; // where the design space's (0, 0) lands
	cv::Mat background_; // rendered once: wall, torso, upper arms, neck, frontal head
	cv::Mat background_profile_, background_back_; // "face_turn" only: the turned head
	cv::Mat person_mask_;  // the person in background_, so the distractor passes behind
	cv::Mat skin_texture_; // CV_32FC3 offsets added to the skin tone, in hand-local pixels
	// "rwth": per-frame palm centres in design units, from the recording or the fallback.
	std::vector<cv::Point2d> recorded_right_, recorded_left_;
};

} // namespace handtrack
