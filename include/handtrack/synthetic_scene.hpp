// A deterministic renderer of a signer facing the camera: textured
// background, torso, neck, a face the Viola-Jones cascade finds, and two
// skin-textured hands, with exact per-frame ground truth. Each scene
// stresses one part of the method.
#pragma once

#include <opencv2/core.hpp>

#include <string>
#include <string_view>
#include <vector>

namespace handtrack {

struct HandTruth {
	cv::Point2d centre; // centre of the hand's visible shape (palm + fingers), pixels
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

class SyntheticScene {
public:
	// The scenes this renderer knows.
	static const std::vector<SceneInfo> &scenes();
	// False (with *error listing the valid names) for an unknown scene.
	static bool exists(std::string_view name, std::string *error);

	SyntheticScene(std::string_view name, cv::Size size = {640, 480});
	const std::string &name() const { return name_; }
	cv::Size size() const { return size_; }
	int frame_count() const { return frames_; }
	double fps() const { return 30.0; }

	// Renders frame index into bgr (CV_8UC3, size()) and fills truth.
	// Deterministic: the same index always gives the same pixels.
	void render(int index, cv::Mat &bgr, SceneTruth &truth) const;

private:
	std::string name_;
	cv::Size size_;
	int frames_ = 0;
	cv::Mat background_; // rendered once
	cv::Mat skin_texture_;
};

} // namespace handtrack
