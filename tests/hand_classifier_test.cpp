// The hand/non-hand classifiers (hand_classifier.hpp) on synthetic rows with a
// known structure: which columns carry the class, and how.
#include "handtrack/hand_classifier.hpp"
#include "handtrack/hand_detector.hpp"

#include <gtest/gtest.h>
#include <opencv2/ml.hpp>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using handtrack::ClassifierKind;
using handtrack::ClassifierSpec;
using handtrack::FeatureScaling;
using handtrack::FeatureSpec;
using handtrack::HandClassifier;

namespace
{

// Global features: rows of 256 columns.
const FeatureSpec kFeatures{};
constexpr int kColumns = 256;

struct Rows {
	cv::Mat x;
	std::vector<int> y;
};

// Class 1 rows have columns [0, informative) in [0.55, 1], class 0 rows in
// [0, 0.45]: any one of those columns separates the classes with a margin.
// The other columns are noise in [0, 1].
Rows separable(int n, int informative, unsigned seed)
{
	std::mt19937 rng(seed);
	std::uniform_real_distribution<float> u(0.0f, 1.0f);
	Rows r{cv::Mat(n, kColumns, CV_32F), std::vector<int>(size_t(n))};
	for (int i = 0; i < n; ++i) {
		const int label = i % 2;
		r.y[size_t(i)] = label;
		float *p = r.x.ptr<float>(i);
		for (int c = 0; c < kColumns; ++c)
			p[c] = c < informative ? (label ? 0.55f : 0.0f) + 0.45f * u(rng) : u(rng);
	}
	return r;
}

// Column 0 is the class plus noise that overlaps the other class, so trees
// disagree on some rows; the rest is noise.
Rows overlapping(int n, unsigned seed)
{
	std::mt19937 rng(seed);
	std::uniform_real_distribution<float> u(0.0f, 1.0f);
	Rows r{cv::Mat(n, kColumns, CV_32F), std::vector<int>(size_t(n))};
	for (int i = 0; i < n; ++i) {
		const int label = i % 2;
		r.y[size_t(i)] = label;
		float *p = r.x.ptr<float>(i);
		for (int c = 0; c < kColumns; ++c)
			p[c] = u(rng);
		p[0] = float(label) + 1.5f * u(rng);
	}
	return r;
}

// Hands (1) on the disc r <= 1, non-hands (0) on the ring 2 <= r <= 3, in
// columns 0 and 1 (offset so that the scaling has work to do); the other
// columns are constant. No line separates a disc from a ring around it.
Rows rings(int n, unsigned seed)
{
	std::mt19937 rng(seed);
	std::uniform_real_distribution<float> u(0.0f, 1.0f);
	Rows r{cv::Mat(n, kColumns, CV_32F, cv::Scalar(0.25f)), std::vector<int>(size_t(n))};
	for (int i = 0; i < n; ++i) {
		const int label = i % 2;
		r.y[size_t(i)] = label;
		const float radius = label ? u(rng) : 2.0f + u(rng);
		const float angle = 6.2831853f * u(rng);
		r.x.at<float>(i, 0) = 10.0f + radius * std::cos(angle);
		r.x.at<float>(i, 1) = -4.0f + radius * std::sin(angle);
	}
	return r;
}

std::vector<float> scores(const HandClassifier &c, const cv::Mat &x)
{
	std::vector<float> s(size_t(x.rows));
	for (int i = 0; i < x.rows; ++i)
		s[size_t(i)] = c.score(x.ptr<float>(i));
	return s;
}

double accuracy(const std::vector<float> &s, const std::vector<int> &y)
{
	int right = 0;
	for (size_t i = 0; i < s.size(); ++i)
		right += (s[i] >= 0.5f) == (y[i] == 1);
	return double(right) / double(s.size());
}

ClassifierSpec forest_spec(int trees)
{
	ClassifierSpec s;
	s.kind = ClassifierKind::RandomForest;
	s.trees = trees;
	return s;
}

ClassifierSpec svm_spec(int folds, int grid_samples)
{
	ClassifierSpec s;
	s.kind = ClassifierKind::Svm;
	s.svm_folds = folds;
	s.svm_grid_samples = grid_samples;
	return s;
}

std::unique_ptr<HandClassifier> train(const ClassifierSpec &spec, const Rows &r,
				      std::vector<std::string> *progress = nullptr)
{
	std::string error;
	auto c = HandClassifier::train(
		kFeatures, spec, r.x, r.y,
		[&](std::string_view what, double f) {
			if (progress)
				progress->push_back(std::string(what) + " " + std::to_string(f));
		},
		&error);
	EXPECT_TRUE(c) << error;
	return c;
}

class ModelDir
{
public:
	ModelDir()
	{
		std::string pattern =
			(fs::temp_directory_path() / "handtrack_classifier_XXXXXX").string();
		if (mkdtemp(pattern.data()) != nullptr)
			path_ = pattern;
	}
	~ModelDir()
	{
		std::error_code ignored;
		if (!path_.empty())
			fs::remove_all(path_, ignored);
	}
	ModelDir(const ModelDir &) = delete;
	ModelDir &operator=(const ModelDir &) = delete;
	std::string file(const std::string &name) const { return (path_ / name).string(); }

private:
	fs::path path_;
};

std::string read_text(const std::string &path)
{
	std::ifstream in(path);
	std::stringstream s;
	s << in.rdbuf();
	return s.str();
}

void write_text(const std::string &path, const std::string &text)
{
	std::ofstream(path) << text;
}

// The text with its one occurrence of from replaced by to.
std::string replaced(std::string text, const std::string &from, const std::string &to)
{
	const size_t at = text.find(from);
	EXPECT_NE(at, std::string::npos) << "'" << from << "' not in the model file";
	if (at != std::string::npos)
		text.replace(at, from.size(), to);
	return text;
}

} // namespace

TEST(HandClassifierNames, KindRoundTrip)
{
	for (ClassifierKind k : {ClassifierKind::RandomForest, ClassifierKind::Svm}) {
		ClassifierKind back = ClassifierKind::RandomForest;
		ASSERT_TRUE(handtrack::parse_classifier_kind(handtrack::to_string(k), back));
		EXPECT_EQ(back, k);
	}
	EXPECT_EQ(handtrack::to_string(ClassifierKind::RandomForest), "rf");
	EXPECT_EQ(handtrack::to_string(ClassifierKind::Svm), "svm");
	ClassifierKind k = ClassifierKind::Svm;
	EXPECT_FALSE(handtrack::parse_classifier_kind("RF", k));
	EXPECT_FALSE(handtrack::parse_classifier_kind("forest", k));
	EXPECT_EQ(k, ClassifierKind::Svm);
}

TEST(HandClassifierTrain, RejectsBadRowsLabelsAndSpecs)
{
	const Rows r = separable(20, 8, 1);
	std::string error;
	EXPECT_FALSE(HandClassifier::train(kFeatures, forest_spec(3), r.x.colRange(0, 100), r.y, {},
					   &error));
	EXPECT_NE(error.find("256"), std::string::npos) << error;
	EXPECT_NE(error.find("100 columns"), std::string::npos) << error;

	std::vector<int> short_labels(r.y.begin(), r.y.end() - 1);
	EXPECT_FALSE(
		HandClassifier::train(kFeatures, forest_spec(3), r.x, short_labels, {}, &error));
	EXPECT_NE(error.find("19 labels"), std::string::npos) << error;

	std::vector<int> one_class(r.y.size(), 1);
	EXPECT_FALSE(HandClassifier::train(kFeatures, forest_spec(3), r.x, one_class, {}, &error));
	EXPECT_NE(error.find("both classes"), std::string::npos) << error;

	std::vector<int> bad_label = r.y;
	bad_label[3] = 2;
	EXPECT_FALSE(HandClassifier::train(kFeatures, forest_spec(3), r.x, bad_label, {}, &error));
	EXPECT_NE(error.find("label 3 is 2"), std::string::npos) << error;

	EXPECT_FALSE(HandClassifier::train(kFeatures, forest_spec(0), r.x, r.y, {}, &error));
	EXPECT_NE(error.find("trees"), std::string::npos) << error;
	EXPECT_FALSE(HandClassifier::train(kFeatures, svm_spec(1, 100), r.x, r.y, {}, &error));
	EXPECT_NE(error.find("svm_folds"), std::string::npos) << error;
}

// The thesis parameters (100 trees, depth 50, 64 split variables) on rows
// that half the columns separate: every tree that splits on one of them is
// pure, so the votes are (nearly) unanimous.
TEST(HandClassifierForest, SeparableRowsAreLearntWithNearUnanimousVotes)
{
	const Rows r = separable(200, 128, 2);
	std::vector<std::string> progress;
	auto c = train(ClassifierSpec{}, r, &progress);
	ASSERT_TRUE(c);
	ASSERT_GE(progress.size(), 2u);
	EXPECT_EQ(progress.front(), "training forest 0.000000");
	EXPECT_EQ(progress.back(), "training forest 1.000000");
	const std::vector<float> s = scores(*c, r.x);
	EXPECT_EQ(accuracy(s, r.y), 1.0);
	for (size_t i = 0; i < s.size(); ++i) {
		if (r.y[i])
			EXPECT_GE(s[i], 0.9f) << "row " << i;
		else
			EXPECT_LE(s[i], 0.1f) << "row " << i;
	}
	// Unseen rows of the same distribution.
	const Rows fresh = separable(100, 128, 3);
	EXPECT_EQ(accuracy(scores(*c, fresh.x), fresh.y), 1.0);
}

// The score is the fraction of trees whose leaf says hand, counted here by
// walking the saved trees (OpenCV's public node and split arrays) the way
// DTrees descends: an ordered split goes left when value <= threshold.
TEST(HandClassifierForest, ScoreIsTheFractionOfTreesVotingHand)
{
	const Rows r = overlapping(120, 4);
	constexpr int kTrees = 9;
	auto c = train(forest_spec(kTrees), r);
	ASSERT_TRUE(c);
	const ModelDir dir;
	const std::string path = dir.file("forest.yml");
	std::string error;
	ASSERT_TRUE(c->save(path, &error)) << error;

	cv::FileStorage fs(path, cv::FileStorage::READ);
	auto forest = cv::ml::RTrees::create();
	forest->read(fs["model"]);
	ASSERT_EQ(forest->getRoots().size(), size_t(kTrees));
	const auto &nodes = forest->getNodes();
	const auto &splits = forest->getSplits();

	int fractional = 0;
	for (int i = 0; i < r.x.rows; ++i) {
		const float *row = r.x.ptr<float>(i);
		int hand = 0;
		for (int root : forest->getRoots()) {
			int n = root;
			while (nodes[size_t(n)].split >= 0) {
				const auto &split = splits[size_t(nodes[size_t(n)].split)];
				n = row[split.varIdx] <= split.c ? nodes[size_t(n)].left
								 : nodes[size_t(n)].right;
			}
			hand += nodes[size_t(n)].value == 1.0;
		}
		EXPECT_EQ(c->score(row), float(hand) / kTrees) << "row " << i;
		fractional += hand > 0 && hand < kTrees;
	}
	// The rows are noisy enough that the trees disagree somewhere.
	EXPECT_GT(fractional, 0);
}

// A loaded forest scores from its compact copy (OpenCV's is let go): the shipped model's
// scores must be OpenCV's own vote fractions, on rows shaped like its features (256-bin
// histograms summing to 1, mostly near-empty bins, some rows sparse).
TEST(HandClassifierForest, ALoadedForestVotesAsOpenCvDoes)
{
	const std::string path = handtrack::default_model_path();
	std::string error;
	auto c = HandClassifier::load(path, &error);
	ASSERT_TRUE(c) << error;
	cv::FileStorage fs(path, cv::FileStorage::READ);
	auto forest = cv::ml::RTrees::create();
	forest->read(fs["model"]);
	const int n = forest->getVarCount();
	ASSERT_EQ(n, handtrack::feature_length(c->features()));
	std::mt19937 rng(7);
	std::exponential_distribution<float> mass(1.0f);
	std::uniform_int_distribution<int> sparse(0, 3);
	int fractional = 0;
	cv::Mat row(1, n, CV_32F), votes;
	for (int i = 0; i < 1500; ++i) {
		float sum = 0.0f;
		const bool few = sparse(rng) == 0;
		for (int j = 0; j < n; ++j) {
			const float m = mass(rng);
			row.at<float>(j) = few && m < 2.5f ? 0.0f : m * m;
			sum += row.at<float>(j);
		}
		if (sum > 0.0f)
			row /= sum;
		forest->getVotes(row, votes, 0);
		int hand = 0, total = 0;
		for (int j = 0; j < votes.cols; ++j) {
			total += votes.at<int>(1, j);
			hand += votes.at<int>(0, j) == 1 ? votes.at<int>(1, j) : 0;
		}
		const float score = c->score(row.ptr<float>());
		ASSERT_EQ(score, float(hand) / float(total)) << "row " << i;
		fractional += score > 0.0f && score < 1.0f;
	}
	EXPECT_GT(fractional, 100);
	// What OpenCV's form held is gone: the loaded forest is not saved again.
	const ModelDir dir;
	EXPECT_FALSE(c->save(dir.file("again.yml"), &error));
	EXPECT_NE(error.find("save the classifier that was trained"), std::string::npos) << error;
}

TEST(HandClassifierForest, TrainingIsDeterministicPerSeedAndKeepsTheRng)
{
	const Rows r = overlapping(120, 5);
	cv::theRNG().state = 12345;
	auto a = train(forest_spec(15), r);
	EXPECT_EQ(cv::theRNG().state, 12345u);
	cv::theRNG().state = 999; // the caller's state does not matter
	auto b = train(forest_spec(15), r);
	ClassifierSpec other = forest_spec(15);
	other.seed = 2;
	auto d = train(other, r);
	ASSERT_TRUE(a && b && d);
	EXPECT_EQ(scores(*a, r.x), scores(*b, r.x));
	EXPECT_NE(scores(*a, r.x), scores(*d, r.x));
}

TEST(HandClassifierForest, SaveLoadGivesIdenticalScores)
{
	const Rows r = overlapping(120, 6);
	ClassifierSpec spec = forest_spec(11);
	spec.depth = 7;
	spec.split_variables = 20;
	spec.seed = 4000000000u; // above INT_MAX: survives FileStorage's int
	FeatureSpec features;
	features.lbp = handtrack::LbpVariant::Uniform;
	features.skin_filter = false;
	std::string error;
	auto c = HandClassifier::train(features, spec, r.x, r.y, {}, &error);
	ASSERT_TRUE(c) << error;
	const std::vector<float> want = scores(*c, r.x);
	const ModelDir dir;
	for (const char *name : {"m.yml", "m.yml.gz"}) {
		SCOPED_TRACE(name);
		const std::string path = dir.file(name);
		ASSERT_TRUE(c->save(path, &error)) << error;
		auto back = HandClassifier::load(path, &error);
		ASSERT_TRUE(back) << error;
		EXPECT_EQ(back->features(), features);
		EXPECT_EQ(back->spec().kind, ClassifierKind::RandomForest);
		EXPECT_EQ(back->spec().trees, 11);
		EXPECT_EQ(back->spec().depth, 7);
		EXPECT_EQ(back->spec().split_variables, 20);
		EXPECT_EQ(back->spec().seed, 4000000000u);
		EXPECT_EQ(scores(*back, r.x), want);
	}
	// gzip: the file starts with gzip's magic bytes.
	const std::string gz = read_text(dir.file("m.yml.gz"));
	ASSERT_GE(gz.size(), 2u);
	EXPECT_EQ(static_cast<unsigned char>(gz[0]), 0x1f);
	EXPECT_EQ(static_cast<unsigned char>(gz[1]), 0x8b);
}

TEST(HandClassifierLoad, ErrorsNameTheFileAndTheKey)
{
	const Rows r = separable(40, 16, 7);
	auto c = train(forest_spec(3), r);
	ASSERT_TRUE(c);
	const ModelDir dir;
	const std::string good = dir.file("good.yml");
	std::string error;
	ASSERT_TRUE(c->save(good, &error)) << error;
	const std::string text = read_text(good);

	const std::string missing = dir.file("missing.yml");
	EXPECT_FALSE(HandClassifier::load(missing, &error));
	EXPECT_NE(error.find(missing), std::string::npos) << error;

	struct Case {
		const char *name, *from, *to, *says;
	};
	const Case cases[] = {
		{"version.yml", "format_version: 1", "format_version: 2",
		 "handtrack_hand_classifier.format_version is 2"},
		{"lbp.yml", "lbp: elbp", "lbp: xlbp", "features.lbp: unknown LBP variant 'xlbp'"},
		{"form.yml", "form: global", "form: globl", "features.form: unknown feature form"},
		{"kind.yml", "kind: rf", "kind: boost",
		 "classifier.kind: unknown classifier 'boost'"},
		{"length.yml", "length: 256", "length: 255", "length is 255"},
		{"trees.yml", "trees: 3", "trees: many", "classifier.trees is not an integer"},
		{"header.yml", "handtrack_hand_classifier:", "something_else:",
		 "no handtrack_hand_classifier node"},
	};
	for (const Case &k : cases) {
		SCOPED_TRACE(k.name);
		const std::string path = dir.file(k.name);
		write_text(path, replaced(text, k.from, k.to));
		EXPECT_FALSE(HandClassifier::load(path, &error));
		EXPECT_NE(error.find(path), std::string::npos) << error;
		EXPECT_NE(error.find(k.says), std::string::npos) << error;
	}

	const std::string garbage = dir.file("garbage.yml");
	write_text(garbage, "%YAML:1.0\n---\n[ unbalanced: {\n");
	EXPECT_FALSE(HandClassifier::load(garbage, &error));
	EXPECT_NE(error.find(garbage), std::string::npos) << error;
}

// A 3-row matrix: column 0 spans [0, 10], column 1 is constant, column 2
// spans [-2, 2] (in rows 0, 1 and 2 at its minimum, maximum and middle).
TEST(HandClassifierScaling, MapsTrainingRangeToMinusOneOne)
{
	const cv::Mat rows = (cv::Mat_<float>(3, 3) << 0, 5, -2, //
			      10, 5, 2,                          //
			      5, 5, 0);
	const FeatureScaling s = FeatureScaling::fit(rows);
	ASSERT_EQ(s.length(), 3);
	EXPECT_EQ(s.lo, (std::vector<float>{0, 5, -2}));
	EXPECT_EQ(s.hi, (std::vector<float>{10, 5, 2}));
	const float want[3][3] = {{-1, 0, -1}, {1, 0, 1}, {0, 0, 0}};
	for (int i = 0; i < 3; ++i) {
		float out[3];
		s.apply(rows.ptr<float>(i), out);
		for (int j = 0; j < 3; ++j)
			EXPECT_FLOAT_EQ(out[j], want[i][j]) << i << "," << j;
	}
	// Outside the training range: not clipped. 2 (20 - 0) / 10 - 1 = 3;
	// 2 (1 + 2) / 4 - 1 = 0.5; the constant column stays 0.
	const float beyond[3] = {20, 7, 1};
	float out[3];
	s.apply(beyond, out);
	EXPECT_FLOAT_EQ(out[0], 3.0f);
	EXPECT_FLOAT_EQ(out[1], 0.0f);
	EXPECT_FLOAT_EQ(out[2], 0.5f);
}

// The rings need a curved boundary: a linear SVM fails where the RBF one,
// with C and gamma from the grid, succeeds. Hands score above 0.5.
TEST(HandClassifierSvm, RbfSeparatesRingsALineCannot)
{
	const Rows r = rings(240, 8);
	std::vector<std::string> progress;
	// 120 of 240 rows for the grid: the subsample and the final training on
	// all rows both run.
	auto c = train(svm_spec(3, 120), r, &progress);
	ASSERT_TRUE(c);
	ASSERT_GE(progress.size(), 4u);
	EXPECT_EQ(progress.front(), "svm grid 0.000000");
	EXPECT_EQ(progress.back(), "training svm 1.000000");

	const std::vector<float> s = scores(*c, r.x);
	EXPECT_GT(accuracy(s, r.y), 0.95);
	const Rows fresh = rings(200, 9);
	EXPECT_GT(accuracy(scores(*c, fresh.x), fresh.y), 0.95);

	// The sign: the disc's centre is a hand, a point mid-ring is not.
	std::vector<float> centre(kColumns, 0.25f), ring(kColumns, 0.25f);
	centre[0] = 10.0f, centre[1] = -4.0f;
	ring[0] = 12.5f, ring[1] = -4.0f;
	EXPECT_GT(c->score(centre.data()), 0.5f);
	EXPECT_LT(c->score(ring.data()), 0.5f);
	double hand_mean = 0;
	for (size_t i = 0; i < s.size(); ++i)
		hand_mean += r.y[i] ? s[i] / 120.0 : 0.0;
	EXPECT_GT(hand_mean, 0.5);

	// C and gamma are points of the LIBSVM grid: 2^-5, 2^-3, ..., 2^15 and
	// 2^-15, 2^-13, ..., 2^3.
	const double lc = std::log2(c->svm_c()), lg = std::log2(c->svm_gamma());
	EXPECT_NEAR(lc, std::round(lc), 1e-9);
	EXPECT_NEAR(lg, std::round(lg), 1e-9);
	EXPECT_EQ(std::abs(int(std::round(lc))) % 2, 1);
	EXPECT_EQ(std::abs(int(std::round(lg))) % 2, 1);
	EXPECT_GE(lc, -5.0);
	EXPECT_LE(lc, 15.0);
	EXPECT_GE(lg, -15.0);
	EXPECT_LE(lg, 3.0);

	// The scaling came from all training rows: column 0 spans about 10 +- 3.
	ASSERT_EQ(c->scaling().length(), kColumns);
	EXPECT_NEAR(c->scaling().lo[0], 7.0f, 0.1f);
	EXPECT_NEAR(c->scaling().hi[0], 13.0f, 0.1f);
	EXPECT_EQ(c->scaling().lo[5], 0.25f);
	EXPECT_EQ(c->scaling().hi[5], 0.25f);

	// A linear SVM (OpenCV's, on the same two columns) does no better than
	// about the majority class.
	auto linear = cv::ml::SVM::create();
	linear->setType(cv::ml::SVM::C_SVC);
	linear->setKernel(cv::ml::SVM::LINEAR);
	const cv::Mat xy = r.x.colRange(0, 2).clone();
	linear->train(xy, cv::ml::ROW_SAMPLE, cv::Mat(r.y, true));
	int right = 0;
	for (int i = 0; i < xy.rows; ++i)
		right += int(linear->predict(xy.row(i))) == r.y[size_t(i)];
	EXPECT_LT(double(right) / xy.rows, 0.8);
}

TEST(HandClassifierSvm, SaveLoadGivesIdenticalScoresAndIsDeterministic)
{
	const Rows r = rings(120, 10);
	auto c = train(svm_spec(3, 3000), r);
	auto again = train(svm_spec(3, 3000), r);
	ASSERT_TRUE(c && again);
	const std::vector<float> want = scores(*c, r.x);
	EXPECT_EQ(scores(*again, r.x), want);
	const ModelDir dir;
	std::string error;
	for (const char *name : {"svm.yml", "svm.yml.gz"}) {
		SCOPED_TRACE(name);
		const std::string path = dir.file(name);
		ASSERT_TRUE(c->save(path, &error)) << error;
		auto back = HandClassifier::load(path, &error);
		ASSERT_TRUE(back) << error;
		EXPECT_EQ(back->spec().kind, ClassifierKind::Svm);
		EXPECT_EQ(back->spec().svm_folds, 3);
		EXPECT_EQ(back->scaling(), c->scaling());
		EXPECT_EQ(back->svm_c(), c->svm_c());
		EXPECT_EQ(back->svm_gamma(), c->svm_gamma());
		EXPECT_EQ(scores(*back, r.x), want);
	}
	const std::string text = read_text(dir.file("svm.yml"));
	const std::string cut = dir.file("noscale.yml");
	write_text(cut, replaced(text, "svm_scaling:", "svm_scaling_gone:"));
	EXPECT_FALSE(HandClassifier::load(cut, &error));
	EXPECT_NE(error.find("svm_scaling is missing"), std::string::npos) << error;
}
