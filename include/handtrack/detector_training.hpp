// Training and scoring the hand/non-hand detector on the patch set
// (patch_dataset.hpp): what `handtrack train`, `detect-eval` and
// `detect-compare` share, so that all three see the same rows.
#pragma once

#include "handtrack/hand_classifier.hpp"
#include "handtrack/hand_features.hpp"
#include "handtrack/patch_dataset.hpp"

#include <opencv2/core.hpp>

#include <functional>
#include <string>
#include <vector>

namespace handtrack
{

// The confusion matrix on one split (hand = positive).
struct DetectionScore {
	int tp = 0, fp = 0, tn = 0, fn = 0;
	int total() const { return tp + fp + tn + fn; }
	double accuracy() const { return total() ? double(tp + tn) / total() : 0.0; }
	double precision() const { return tp + fp ? double(tp) / (tp + fp) : 0.0; }
	double recall() const { return tp + fn ? double(tp) / (tp + fn) : 0.0; }
};

struct FeatureRows {
	cv::Mat rows;            // CV_32F, one row per sample
	std::vector<int> labels; // 1 = hand
};

// Extra training copies of each sample (augmentation; never for scoring).
struct Augmentation {
	// The left-right mirror image: a right hand mirrored is a left hand.
	bool mirror = false;
	// Copies as the tracker sees a hand: the crop shrunk so its shorter side is
	// 12 to 36 pixels (a hand in a 320-pixel-wide frame), blurred with a sigma
	// of 0 to 1.5 of those pixels (motion), every other one mirrored.
	int degraded = 0;
	int copies() const { return (mirror ? 2 : 1) + degraded; }
	bool operator==(const Augmentation &) const = default;
};

// Feature rows of every sample of one split (test = the held-out one), each
// followed by its augmented copies. False with *error when an image cannot be
// read.
bool extract_rows(const PatchSet &set, bool test, const FeatureSpec &spec,
		  const Augmentation &augment, FeatureRows &out, std::string *error,
		  const std::function<void(double)> &progress = {});

DetectionScore score_rows(const HandClassifier &classifier, const FeatureRows &rows);

} // namespace handtrack
