// Stage: the hand/non-hand decision (ALGORITHM.md section 2, thesis 4.1.2-4.1.3).
// Input: a feature row (FeatureExtractor). Output: a score in [0, 1] and the
// decision score >= 0.5.
// State: the trained model. Cost: one random-forest or SVM prediction.
// A model file (OpenCV FileStorage, YAML, gzip when the name ends in .gz)
// holds the feature spec, the [-1, 1] scaling (SVM), and the classifier, so a
// model is self-describing and the tracker needs nothing else to use it.
#pragma once

#include "handtrack/hand_features.hpp"

#include <opencv2/core.hpp>

#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace handtrack
{

enum class ClassifierKind { RandomForest, Svm };
std::string_view to_string(ClassifierKind k); // "rf", "svm"
bool parse_classifier_kind(std::string_view name, ClassifierKind &out);

struct ClassifierSpec {
	ClassifierKind kind = ClassifierKind::RandomForest;
	// Random forest (thesis' best: 100 trees, depth 50, 64 split variables).
	// OpenCV's trees stop at depth 25 whatever is asked (TreeParams::setMaxDepth
	// clips), so depth 50 trains as 25; the spec keeps what was asked.
	int trees = 100;
	int depth = 50;
	int split_variables = 64; // clipped to the feature length
	// A node with fewer training rows than this is not split: the model's size
	// (a forest of full-depth trees on 30,000 rows is megabytes) for a little
	// accuracy.
	int min_samples = 2;
	// SVM (RBF): C and gamma by k-fold cross-validated grid search on at most
	// svm_grid_samples training rows, then trained on all rows.
	int svm_folds = 5;
	int svm_grid_samples = 3000;
	unsigned seed = 1;
};

// LIBSVM's svm-scale (Hsu et al.): each feature's [min, max] over the training
// rows maps affinely to [-1, 1]; a feature constant in training maps to 0.
// Values outside the training range map outside [-1, 1] (not clipped).
struct FeatureScaling {
	std::vector<float> lo, hi; // per feature, from the training rows
	// rows: CV_32F, one row per sample, at least one row.
	static FeatureScaling fit(const cv::Mat &rows);
	int length() const { return int(lo.size()); }
	// Writes length() floats.
	void apply(const float *in, float *out) const;
	bool operator==(const FeatureScaling &) const = default;
};

// Progress of a long training: what is being done and the fraction done.
using ProgressFn = std::function<void(std::string_view what, double fraction)>;

class HandClassifier
{
public:
	// rows: CV_32F, one row per sample, feature_length(features) columns;
	// labels: 1 = hand, 0 = not, both present. Training is deterministic for a
	// given spec.seed.
	static std::unique_ptr<HandClassifier>
	train(const FeatureSpec &features, const ClassifierSpec &spec, const cv::Mat &rows,
	      const std::vector<int> &labels, const ProgressFn &progress, std::string *error);
	static std::unique_ptr<HandClassifier> load(const std::string &path, std::string *error);
	// A trained classifier or a loaded SVM; a loaded forest keeps only what its votes
	// need (a fifth of OpenCV's form), and is not saved again.
	bool save(const std::string &path, std::string *error) const;
	~HandClassifier();

	const FeatureSpec &features() const;
	const ClassifierSpec &spec() const;
	// The SVM's [-1, 1] scaling (empty for a forest).
	const FeatureScaling &scaling() const;
	// The C and gamma the cross-validated grid chose (0 for a forest).
	double svm_c() const;
	double svm_gamma() const;
	// Hand score in [0, 1]: the forest's fraction of trees voting hand, or the
	// SVM's decision mapped through a logistic; >= 0.5 means hand. row holds
	// feature_length(features()) floats. A forest's tie counts as hand (OpenCV's
	// own predict() gives the tie to the lower label, not-hand).
	float score(const float *row) const;
	bool is_hand(const float *row) const { return score(row) >= 0.5f; }

private:
	HandClassifier();
	struct Impl;
	std::unique_ptr<Impl> impl_;
};

} // namespace handtrack
