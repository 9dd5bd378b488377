// Stage: "is this region a hand?" (ALGORITHM.md section 2): the feature
// extractor and the classifier of one model file, as the tracker uses them.
// Input: the BGR frame at processing size and a region (a cluster's box).
// Output: the hand score in [0, 1]. State: the model, the extractor's scratch
// (fixed size after the first call). Cost: one 40x30 patch and one prediction
// (about 0.1 ms for the shipped forest).
#pragma once

#include "handtrack/hand_classifier.hpp"
#include "handtrack/hand_features.hpp"

#include <memory>
#include <string>
#include <vector>

namespace handtrack
{

// The model shipped in the repository (models/), which DT uses by default.
std::string default_model_path();

class HandDetector
{
public:
	// path empty = default_model_path(). Null with *error naming the file. kernels: the
	// feature extractor's (the same features either way).
	static std::unique_ptr<HandDetector> load(const std::string &path, std::string *error,
						  Kernels kernels = Kernels::Fast);

	// box is grown by margin (a fraction of its size per side) and clipped.
	float score(const cv::Mat &bgr, const cv::Rect &box, double margin = 0.0);
	const HandClassifier &classifier() const { return *classifier_; }

private:
	HandDetector(std::unique_ptr<HandClassifier> classifier, Kernels kernels);
	std::unique_ptr<HandClassifier> classifier_;
	FeatureExtractor features_;
	std::vector<float> row_;
};

} // namespace handtrack
