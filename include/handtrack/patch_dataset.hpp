// The hand/non-hand patch set, derived deterministically from the shared data
// folder (../shared/data, see its README.md). Never from eval/: those clips are
// for tracking evaluation.
// Positives: the hand boxes of hands/asl_letters (all three Roboflow splits)
// and the hands/sign_digits images. Negatives, like what the tracker asks
// about: faces (Haar) and skin-coloured regions outside the hand boxes of the
// asl_letters images (faces, necks, forearms, skin-coloured background), plus
// clutter: random boxes outside the hand boxes and random crops of negatives/.
// A sign_digits box is the box of its skin pixels (skin_rule_mask, plus 4 %), not
// the whole photo: the tracker's clusters are tight around skin. A negative covers
// less than a fifth of its own area with hand boxes and less than a fifth of any
// hand box. negatives/basketball1,2 are left out: they show a man's hands.
// Split: by source image (Roboflow's augmented copies of one photograph share a
// source), a hash of the source name puts about a fifth in the held-out test set,
// so no source image is in both.
// Source keys: "asl_letters/<name before .rf.>" (whichever of train/valid/test
// the file is in), "sign_digits/<digit>/<file>", "negatives/<scene>" where the
// scene is the file's stem without a trailing number, A/B or "_in_scene"
// (leuvenA and leuvenB are one scene).
// Faces count only when two eyes are found in them: the asl_letters photographs
// hold no faces, and the frontal cascade's hits there are furniture and knuckles,
// so on the shared data there are no Face samples (see patch_dataset.cpp).
// Deterministic: no clock or random_device; each image's random boxes come from a
// generator seeded by its own key, so a sample does not depend on the other files.
// Cost: reads every image once and runs the face cascade (at half size) on the
// asl_letters ones: about 30 s of CPU for the shared data, 18 s on two cores.
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>
#include <opencv2/videoio.hpp>

#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace handtrack
{

enum class PatchKind { Hand, Face, Skin, Clutter };
std::string_view to_string(PatchKind k);

struct PatchSample {
	std::filesystem::path image; // the source file
	int frame = -1;              // a video's frame index; -1 for a still image
	std::string source;          // the source-image key the split is made on
	cv::Rect box;                // in the image's pixels, inside the image
	PatchKind kind = PatchKind::Hand;
	bool hand() const { return kind == PatchKind::Hand; }
	bool test = false; // held out
};

struct PatchSet {
	std::vector<PatchSample> samples; // sorted by image, frame, box: deterministic
	// Counts per split and kind, for reports.
	int count(bool test, PatchKind kind) const;
};

// Fraction done, for progress output.
using DatasetProgressFn = std::function<void(double fraction)>;

// Reads data_dir/hands and data_dir/negatives. Returns false with *error when
// they are missing or unreadable (a folder, an image, an asl_letters label file or
// line, the cascades). progress gets the fraction of images done after each one.
bool build_patch_set(const std::filesystem::path &data_dir, PatchSet &out, std::string *error,
		     const DatasetProgressFn &progress = {});

// Reads a sample's image (a still, or the frame of a video by decoding in order;
// for many frames of one video, read them in increasing order through one
// VideoFrames). False with *error naming the file.
class VideoFrames
{
public:
	bool read(const std::filesystem::path &video, int frame, cv::Mat &out, std::string *error);

private:
	std::filesystem::path open_;
	std::unique_ptr<cv::VideoCapture> capture_;
	int next_ = 0;
};
bool read_sample_image(const PatchSample &s, VideoFrames &videos, cv::Mat &out, std::string *error);

// The split key's hash: FNV-1a 32-bit of the source name; test when % 5 == 0.
std::uint32_t source_hash(std::string_view source);
bool is_test_source(std::string_view source);

} // namespace handtrack
