#include "handtrack/hand_classifier.hpp"

#include <opencv2/ml.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <random>

namespace handtrack
{

namespace
{

constexpr const char *kHeaderNode = "handtrack_hand_classifier";
constexpr const char *kModelNode = "model";
constexpr int kFormatVersion = 1;

// Small leaves, as in Breiman's forests (grown nearly to purity); 2 rather
// than 1 so that a node with one sample is not split again.

} // namespace

std::string_view to_string(ClassifierKind k)
{
	switch (k) {
	case ClassifierKind::RandomForest:
		return "rf";
	case ClassifierKind::Svm:
		return "svm";
	}
	return "?";
}

bool parse_classifier_kind(std::string_view name, ClassifierKind &out)
{
	for (ClassifierKind k : {ClassifierKind::RandomForest, ClassifierKind::Svm})
		if (name == to_string(k)) {
			out = k;
			return true;
		}
	return false;
}

FeatureScaling FeatureScaling::fit(const cv::Mat &rows)
{
	CV_Assert(rows.type() == CV_32F && rows.rows > 0);
	FeatureScaling s;
	const float *first = rows.ptr<float>(0);
	s.lo.assign(first, first + rows.cols);
	s.hi = s.lo;
	for (int r = 1; r < rows.rows; ++r) {
		const float *p = rows.ptr<float>(r);
		for (int c = 0; c < rows.cols; ++c) {
			s.lo[size_t(c)] = std::min(s.lo[size_t(c)], p[c]);
			s.hi[size_t(c)] = std::max(s.hi[size_t(c)], p[c]);
		}
	}
	return s;
}

void FeatureScaling::apply(const float *in, float *out) const
{
	for (size_t i = 0; i < lo.size(); ++i) {
		const double range = double(hi[i]) - double(lo[i]);
		// A constant feature carries no information; 0 keeps it out of the
		// RBF distances (LIBSVM's svm-scale leaves it at the lower bound, which
		// is just as uninformative but sits at -1).
		out[i] = range > 0.0 ? float(2.0 * (double(in[i]) - lo[i]) / range - 1.0) : 0.0f;
	}
}

namespace
{

// What a classifier is; outside Impl so that the helpers below can fill it.
// A random forest as its votes need it: OpenCV keeps 32 bytes a node and 24 a split (with
// the vectors' spare capacity, 7 MB of the daemon's resident set for the shipped model of
// 169,000 nodes); this keeps 10 bytes a node. Each tree is laid out depth first, so a
// node's left child is the next node; right == 0 (never a child's index) marks a leaf.
class CompactForest
{
public:
	// False if the forest has categorical splits (subsets), which this does not walk.
	bool build(const cv::ml::RTrees &forest)
	{
		if (!forest.getSubsets().empty() || forest.getRoots().empty())
			return false;
		// The class labels (row 0 of the votes) name what a leaf's class index is.
		const int n = forest.getVarCount();
		cv::Mat votes;
		forest.getVotes(cv::Mat::zeros(1, n, CV_32F), votes, 0);
		std::vector<int> labels(size_t(votes.cols));
		for (int j = 0; j < votes.cols; ++j)
			labels[size_t(j)] = votes.at<int>(0, j);
		const auto &nodes = forest.getNodes();
		const auto &splits = forest.getSplits();
		roots_.clear();
		threshold_.clear();
		right_.clear();
		var_.clear();
		threshold_.reserve(nodes.size());
		right_.reserve(nodes.size());
		var_.reserve(nodes.size());
		std::vector<std::pair<int, std::size_t>> pending; // node, its parent's slot
		for (int root : forest.getRoots()) {
			roots_.push_back(std::uint32_t(var_.size()));
			pending.assign(1, {root, SIZE_MAX});
			while (!pending.empty()) {
				const auto [at, parent] = pending.back();
				pending.pop_back();
				const std::size_t slot = var_.size();
				// A right child; a left one follows its parent.
				if (parent != SIZE_MAX)
					right_[parent] = std::uint32_t(slot);
				const cv::ml::DTrees::Node &node = nodes[size_t(at)];
				if (node.split < 0) {
					const int label = labels.at(size_t(node.classIdx));
					threshold_.push_back(0.0f);
					right_.push_back(0);
					var_.push_back(label == 1 ? 1 : 0);
					continue;
				}
				const cv::ml::DTrees::Split &split = splits[size_t(node.split)];
				if (split.varIdx < 0 || split.varIdx >= n || n > 65535)
					return false;
				threshold_.push_back(split.c);
				right_.push_back(0); // filled when the right child is laid out
				var_.push_back(std::uint16_t(split.varIdx));
				pending.push_back({node.right, slot});
				pending.push_back({node.left, SIZE_MAX});
			}
		}
		if (var_.size() >= std::size_t(UINT32_MAX))
			return false;
		threshold_.shrink_to_fit();
		right_.shrink_to_fit();
		var_.shrink_to_fit();
		return true;
	}
	bool empty() const { return roots_.empty(); }

	// The fraction of trees whose leaf is labelled 1, as RTrees::getVotes counts them: an
	// ordered split sends a value <= its threshold left (DTrees' first split of a node,
	// surrogates unused). OpenCV's missing-value marker (FLT_MAX) is not looked for:
	// feature rows are fractions.
	float score(const float *row) const
	{
		int hand = 0;
		for (std::uint32_t at : roots_) {
			while (right_[at] != 0)
				at = row[var_[at]] <= threshold_[at] ? at + 1 : right_[at];
			hand += var_[at];
		}
		return float(hand) / float(roots_.size());
	}

private:
	std::vector<std::uint32_t> roots_;
	std::vector<float> threshold_;
	std::vector<std::uint32_t> right_;
	std::vector<std::uint16_t> var_; // a leaf: 1 if it votes hand
};

struct Model {
	FeatureSpec features;
	ClassifierSpec spec;
	FeatureScaling scaling;
	double svm_c = 0.0, svm_gamma = 0.0;
	// A forest: OpenCV's (kept after training, for save) and the compact one that scores.
	// A loaded forest keeps only the compact one.
	cv::Ptr<cv::ml::RTrees> forest;
	CompactForest compact;
	cv::Ptr<cv::ml::SVM> svm;
};

} // namespace

struct HandClassifier::Impl : Model {
};

HandClassifier::HandClassifier() : impl_(std::make_unique<Impl>()) {}
HandClassifier::~HandClassifier() = default;

const FeatureSpec &HandClassifier::features() const
{
	return impl_->features;
}
const ClassifierSpec &HandClassifier::spec() const
{
	return impl_->spec;
}
const FeatureScaling &HandClassifier::scaling() const
{
	return impl_->scaling;
}
double HandClassifier::svm_c() const
{
	return impl_->svm_c;
}
double HandClassifier::svm_gamma() const
{
	return impl_->svm_gamma;
}

namespace
{

bool fail(std::string *error, const std::string &message)
{
	if (error)
		*error = message;
	return false;
}

bool check_spec(const ClassifierSpec &spec, std::string *error)
{
	if (spec.kind == ClassifierKind::RandomForest) {
		if (spec.trees < 1)
			return fail(error, "classifier trees is " + std::to_string(spec.trees) +
						   ", must be >= 1");
		if (spec.depth < 1)
			return fail(error, "classifier depth is " + std::to_string(spec.depth) +
						   ", must be >= 1");
		if (spec.min_samples < 1)
			return fail(error, "classifier min_samples is " +
						   std::to_string(spec.min_samples) +
						   " (at least 1)");
		if (spec.split_variables < 1)
			return fail(error, "classifier split_variables is " +
						   std::to_string(spec.split_variables) +
						   ", must be >= 1");
	} else {
		if (spec.svm_folds < 2)
			return fail(error, "classifier svm_folds is " +
						   std::to_string(spec.svm_folds) +
						   ", must be >= 2");
		if (spec.svm_grid_samples < 2 * spec.svm_folds)
			return fail(error, "classifier svm_grid_samples is " +
						   std::to_string(spec.svm_grid_samples) +
						   ", must be >= 2 x svm_folds (" +
						   std::to_string(2 * spec.svm_folds) + ")");
	}
	return true;
}

// OpenCV's RNG sticks at 0 from a zero state (multiply-with-carry), so seed 0
// takes the state cv::RNG's own constructor gives it.
std::uint64_t rng_state(unsigned seed)
{
	return seed ? std::uint64_t(seed) : 0xffffffffu;
}

// Restores cv::theRNG() when training returns, so that training does not
// change what later users of the thread's generator see.
class ScopedTheRng
{
public:
	explicit ScopedTheRng(unsigned seed) : saved_(cv::theRNG().state)
	{
		cv::theRNG().state = rng_state(seed);
	}
	~ScopedTheRng() { cv::theRNG().state = saved_; }
	ScopedTheRng(const ScopedTheRng &) = delete;
	ScopedTheRng &operator=(const ScopedTheRng &) = delete;

private:
	std::uint64_t saved_;
};

cv::Ptr<cv::ml::RTrees> train_forest(const ClassifierSpec &spec, const cv::Mat &rows,
				     const cv::Mat &responses)
{
	auto forest = cv::ml::RTrees::create();
	// OpenCV clips the depth to 25 (see the header), and reserves room for 2^depth nodes per
	// tree before it grows one: a 32-bit address space cannot hold 2^25 of them
	// (std::length_error "vector::reserve" on armhf), so there the depth stops at 18.
	constexpr int kMaxDepth = sizeof(void *) < 8 ? 18 : 25;
	forest->setMaxDepth(std::min(spec.depth, kMaxDepth));
	forest->setMinSampleCount(spec.min_samples);
	forest->setRegressionAccuracy(0.0f);
	forest->setUseSurrogates(false); // no missing values in feature rows
	forest->setPriors(cv::Mat());
	forest->setCalculateVarImportance(false);
	forest->setActiveVarCount(std::min(spec.split_variables, rows.cols));
	// Exactly spec.trees trees: no early stop on the out-of-bag error.
	forest->setTermCriteria(cv::TermCriteria(cv::TermCriteria::MAX_ITER, spec.trees, 0.0));
	// RTrees draws its bootstrap samples and split variables from
	// cv::theRNG() of this thread.
	const ScopedTheRng rng(spec.seed);
	if (!forest->train(cv::ml::TrainData::create(rows, cv::ml::ROW_SAMPLE, responses)))
		return nullptr;
	return forest;
}

// A fixed-seed Fisher-Yates shuffle (std::shuffle's algorithm differs between
// standard libraries; mt19937's output does not).
void shuffle(std::vector<int> &v, std::mt19937 &rng)
{
	for (size_t i = v.size(); i > 1; --i)
		std::swap(v[i - 1], v[size_t(rng() % i)]);
}

// At most n rows with both classes in their training proportions, each class
// at least min_per_class rows, chosen by spec.seed; in the rows' order.
std::vector<int> stratified_subsample(const std::vector<int> &labels, int n, int min_per_class,
				      unsigned seed)
{
	std::vector<int> hands, others;
	for (size_t i = 0; i < labels.size(); ++i)
		(labels[i] == 1 ? hands : others).push_back(int(i));
	const int total = int(labels.size());
	if (n >= total) {
		std::vector<int> all(labels.size());
		for (int i = 0; i < total; ++i)
			all[size_t(i)] = i;
		return all;
	}
	const int h = int(hands.size()), o = int(others.size());
	int n_hands = int(std::lround(double(n) * h / total));
	n_hands = std::clamp(n_hands, std::min(min_per_class, h), h);
	n_hands = std::min(n_hands, n - std::min(min_per_class, o)); // room for the others
	n_hands = std::max(n_hands, n - o); // too few others: more hands (n < total keeps it <= h)
	const int n_others = n - n_hands;
	std::mt19937 rng(seed);
	shuffle(hands, rng);
	shuffle(others, rng);
	std::vector<int> chosen(hands.begin(), hands.begin() + n_hands);
	chosen.insert(chosen.end(), others.begin(), others.begin() + n_others);
	std::sort(chosen.begin(), chosen.end());
	return chosen;
}

cv::Ptr<cv::ml::SVM> make_svm()
{
	auto svm = cv::ml::SVM::create();
	svm->setType(cv::ml::SVM::C_SVC);
	svm->setKernel(cv::ml::SVM::RBF);
	// OpenCV's default stops the solver after 1000 iterations, far short of
	// convergence on thousands of rows; LIBSVM's stopping rule instead:
	// gradient gap 1e-3, with an iteration cap only against non-convergence.
	svm->setTermCriteria(cv::TermCriteria(cv::TermCriteria::MAX_ITER | cv::TermCriteria::EPS,
					      10'000'000, 1e-3));
	return svm;
}

void report(const ProgressFn &progress, std::string_view what, double fraction)
{
	if (progress)
		progress(what, fraction);
}

bool train_svm(const ClassifierSpec &spec, const cv::Mat &rows, const std::vector<int> &labels,
	       const ProgressFn &progress, Model &out, std::string *error)
{
	out.scaling = FeatureScaling::fit(rows);
	cv::Mat scaled(rows.size(), CV_32F);
	for (int r = 0; r < rows.rows; ++r)
		out.scaling.apply(rows.ptr<float>(r), scaled.ptr<float>(r));
	const cv::Mat responses = cv::Mat(labels, true);

	const std::vector<int> grid_rows =
		stratified_subsample(labels, spec.svm_grid_samples, spec.svm_folds, spec.seed);
	int grid_hands = 0;
	cv::Mat grid_x(int(grid_rows.size()), rows.cols, CV_32F);
	cv::Mat grid_y(int(grid_rows.size()), 1, CV_32S);
	for (size_t i = 0; i < grid_rows.size(); ++i) {
		scaled.row(grid_rows[i]).copyTo(grid_x.row(int(i)));
		grid_y.at<int>(int(i)) = labels[size_t(grid_rows[i])];
		grid_hands += labels[size_t(grid_rows[i])];
	}
	const int grid_others = int(grid_rows.size()) - grid_hands;
	if (std::min(grid_hands, grid_others) < spec.svm_folds)
		return fail(error, "the SVM grid search needs at least svm_folds (" +
					   std::to_string(spec.svm_folds) +
					   ") rows of each class; it has " +
					   std::to_string(grid_hands) + " hand and " +
					   std::to_string(grid_others) + " non-hand rows");

	// The LIBSVM guide's grid (Hsu, Chang and Lin): C = 2^-5, 2^-3, ..., 2^15
	// and gamma = 2^-15, 2^-13, ..., 2^3. OpenCV's grid excludes its maximum,
	// hence one step past the last value.
	const cv::ml::ParamGrid c_grid(std::ldexp(1.0, -5), std::ldexp(1.0, 17), 4.0);
	const cv::ml::ParamGrid gamma_grid(std::ldexp(1.0, -15), std::ldexp(1.0, 5), 4.0);
	auto svm = make_svm();
	report(progress, "svm grid", 0.0);
	// balanced: each fold gets both classes in their proportions.
	if (!svm->trainAuto(cv::ml::TrainData::create(grid_x, cv::ml::ROW_SAMPLE, grid_y),
			    spec.svm_folds, c_grid, gamma_grid,
			    cv::ml::SVM::getDefaultGrid(cv::ml::SVM::P),
			    cv::ml::SVM::getDefaultGrid(cv::ml::SVM::NU),
			    cv::ml::SVM::getDefaultGrid(cv::ml::SVM::COEF),
			    cv::ml::SVM::getDefaultGrid(cv::ml::SVM::DEGREE), true))
		return fail(error, "the SVM grid search failed to train");
	report(progress, "svm grid", 1.0);
	out.svm_c = svm->getC();
	out.svm_gamma = svm->getGamma();

	if (int(grid_rows.size()) < rows.rows) {
		// trainAuto's model saw only the grid rows; the final one sees all.
		report(progress, "training svm", 0.0);
		svm = make_svm();
		svm->setC(out.svm_c);
		svm->setGamma(out.svm_gamma);
		if (!svm->train(cv::ml::TrainData::create(scaled, cv::ml::ROW_SAMPLE, responses)))
			return fail(error, "the SVM failed to train");
		report(progress, "training svm", 1.0);
	}
	out.svm = svm;
	return true;
}

} // namespace

std::unique_ptr<HandClassifier>
HandClassifier::train(const FeatureSpec &features, const ClassifierSpec &spec, const cv::Mat &rows,
		      const std::vector<int> &labels, const ProgressFn &progress,
		      std::string *error)
{
	const int length = feature_length(features);
	if (rows.type() != CV_32F || rows.cols != length) {
		fail(error, "training rows: " + std::to_string(rows.cols) + " columns of type " +
				    cv::typeToString(rows.type()) + ", but features " +
				    describe(features) + " need " + std::to_string(length) +
				    " of type CV_32F");
		return nullptr;
	}
	if (size_t(rows.rows) != labels.size()) {
		fail(error, "training rows: " + std::to_string(rows.rows) + " rows but " +
				    std::to_string(labels.size()) + " labels");
		return nullptr;
	}
	int hands = 0;
	for (size_t i = 0; i < labels.size(); ++i) {
		if (labels[i] != 0 && labels[i] != 1) {
			fail(error, "training label " + std::to_string(i) + " is " +
					    std::to_string(labels[i]) + ", must be 0 or 1");
			return nullptr;
		}
		hands += labels[i];
	}
	if (hands == 0 || hands == rows.rows) {
		fail(error, "training rows: " + std::to_string(hands) + " hand and " +
				    std::to_string(rows.rows - hands) +
				    " non-hand rows; both classes are needed");
		return nullptr;
	}
	if (!check_spec(spec, error))
		return nullptr;

	std::unique_ptr<HandClassifier> c(new HandClassifier());
	c->impl_->features = features;
	c->impl_->spec = spec;
	try {
		if (spec.kind == ClassifierKind::RandomForest) {
			report(progress, "training forest", 0.0);
			c->impl_->forest = train_forest(spec, rows, cv::Mat(labels, true));
			if (!c->impl_->forest) {
				fail(error, "the random forest failed to train");
				return nullptr;
			}
			c->impl_->compact.build(*c->impl_->forest);
			report(progress, "training forest", 1.0);
		} else if (!train_svm(spec, rows, labels, progress, *c->impl_, error)) {
			return nullptr;
		}
	} catch (const cv::Exception &e) {
		fail(error, std::string("training ") + std::string(to_string(spec.kind)) +
				    ": OpenCV: " + e.what());
		return nullptr;
	}
	return c;
}

float HandClassifier::score(const float *row) const
{
	const int n = feature_length(impl_->features);
	if (!impl_->compact.empty())
		return impl_->compact.score(row);
	if (impl_->forest) {
		// getVotes: row 0 holds the class labels, row 1 each class's count
		// of trees. predict() would give the majority label, and
		// predict(RAW_OUTPUT) the sum of the leaves' labels (a count of the
		// label-1 votes only because the labels are 0 and 1).
		const cv::Mat sample(1, n, CV_32F, const_cast<float *>(row));
		cv::Mat votes;
		impl_->forest->getVotes(sample, votes, 0);
		int hand = 0, total = 0;
		for (int j = 0; j < votes.cols; ++j) {
			total += votes.at<int>(1, j);
			if (votes.at<int>(0, j) == 1)
				hand = votes.at<int>(1, j);
		}
		return total > 0 ? float(hand) / float(total) : 0.0f;
	}
	thread_local std::vector<float> scaled;
	scaled.resize(size_t(n));
	impl_->scaling.apply(row, scaled.data());
	const cv::Mat sample(1, n, CV_32F, scaled.data());
	// A 2-class SVM's raw output is positive for the first class label in
	// sorted order (vote[sum > 0 ? i : j] in OpenCV's predict), here 0 =
	// non-hand: hand is the negative side.
	const double d = impl_->svm->predict(sample, cv::noArray(), cv::ml::StatModel::RAW_OUTPUT);
	return float(1.0 / (1.0 + std::exp(d)));
}

bool HandClassifier::save(const std::string &path, std::string *error) const
{
	if (!impl_->forest && !impl_->svm)
		return fail(error, path + ": a loaded forest is kept only as its votes need it; "
					  "save the classifier that was trained");
	try {
		cv::FileStorage fs(path, cv::FileStorage::WRITE | cv::FileStorage::FORMAT_YAML);
		if (!fs.isOpened())
			return fail(error, path + ": cannot write the model file");
		const FeatureSpec &f = impl_->features;
		const ClassifierSpec &s = impl_->spec;
		fs << kHeaderNode << "{";
		fs << "format_version" << kFormatVersion;
		fs << "features"
		   << "{";
		fs << "lbp" << std::string(to_string(f.lbp));
		fs << "form" << std::string(to_string(f.form));
		fs << "skin_filter" << int(f.skin_filter);
		fs << "}";
		fs << "classifier"
		   << "{";
		fs << "kind" << std::string(to_string(s.kind));
		fs << "trees" << s.trees << "depth" << s.depth;
		fs << "split_variables" << s.split_variables << "min_samples" << s.min_samples;
		fs << "svm_folds" << s.svm_folds << "svm_grid_samples" << s.svm_grid_samples;
		// FileStorage has no unsigned type; the bits survive the cast.
		fs << "seed" << int(s.seed);
		fs << "}";
		fs << "length" << feature_length(f);
		if (impl_->svm) {
			fs << "svm_c" << impl_->svm_c << "svm_gamma" << impl_->svm_gamma;
			fs << "svm_scaling"
			   << "{";
			fs << "lo" << impl_->scaling.lo << "hi" << impl_->scaling.hi;
			fs << "}";
		}
		fs << "}";
		fs << kModelNode << "{";
		if (impl_->forest)
			impl_->forest->write(fs);
		else
			impl_->svm->write(fs);
		fs << "}";
		fs.release();
	} catch (const cv::Exception &e) {
		return fail(error, path + ": cannot write the model file: OpenCV: " + e.what());
	}
	return true;
}

namespace
{

// Reads parent[key] as an int; where names the parent for the message.
bool read_int(const cv::FileNode &parent, const std::string &where, const char *key, int &out,
	      std::string *error)
{
	const cv::FileNode n = parent[key];
	if (!n.isInt())
		return fail(error,
			    where + "." + key + (n.empty() ? " is missing" : " is not an integer"));
	out = int(n);
	return true;
}

bool read_string(const cv::FileNode &parent, const std::string &where, const char *key,
		 std::string &out, std::string *error)
{
	const cv::FileNode n = parent[key];
	if (!n.isString())
		return fail(error,
			    where + "." + key + (n.empty() ? " is missing" : " is not a string"));
	out = std::string(n);
	return true;
}

bool read_header(const cv::FileNode &h, const std::string &where, Model &out, int &length,
		 std::string *error)
{
	int version = 0;
	if (!read_int(h, where, "format_version", version, error))
		return false;
	if (version != kFormatVersion)
		return fail(error, where + ".format_version is " + std::to_string(version) +
					   ", this build reads " + std::to_string(kFormatVersion));

	const std::string fw = where + ".features";
	const cv::FileNode fn = h["features"];
	if (!fn.isMap())
		return fail(error, fw + " is missing");
	std::string name;
	if (!read_string(fn, fw, "lbp", name, error))
		return false;
	if (!parse_lbp_variant(name, out.features.lbp))
		return fail(error,
			    fw + ".lbp: unknown LBP variant '" + name + "' (olbp, elbp, ulbp)");
	if (!read_string(fn, fw, "form", name, error))
		return false;
	if (!parse_feature_form(name, out.features.form))
		return fail(error, fw + ".form: unknown feature form '" + name +
					   "' (image, local, global)");
	int skin = 0;
	if (!read_int(fn, fw, "skin_filter", skin, error))
		return false;
	if (skin != 0 && skin != 1)
		return fail(error,
			    fw + ".skin_filter is " + std::to_string(skin) + ", must be 0 or 1");
	out.features.skin_filter = skin == 1;

	const std::string cw = where + ".classifier";
	const cv::FileNode cn = h["classifier"];
	if (!cn.isMap())
		return fail(error, cw + " is missing");
	if (!read_string(cn, cw, "kind", name, error))
		return false;
	if (!parse_classifier_kind(name, out.spec.kind))
		return fail(error, cw + ".kind: unknown classifier '" + name + "' (rf, svm)");
	int seed = 0;
	if (!read_int(cn, cw, "trees", out.spec.trees, error) ||
	    !read_int(cn, cw, "depth", out.spec.depth, error) ||
	    !read_int(cn, cw, "split_variables", out.spec.split_variables, error) ||
	    !read_int(cn, cw, "min_samples", out.spec.min_samples, error) ||
	    !read_int(cn, cw, "svm_folds", out.spec.svm_folds, error) ||
	    !read_int(cn, cw, "svm_grid_samples", out.spec.svm_grid_samples, error) ||
	    !read_int(cn, cw, "seed", seed, error))
		return false;
	out.spec.seed = unsigned(seed);

	if (!read_int(h, where, "length", length, error))
		return false;
	if (length != feature_length(out.features))
		return fail(error, where + ".length is " + std::to_string(length) +
					   ", but features " + describe(out.features) + " have " +
					   std::to_string(feature_length(out.features)));
	if (out.spec.kind == ClassifierKind::Svm) {
		const cv::FileNode c = h["svm_c"], g = h["svm_gamma"];
		if (!c.isReal() || !g.isReal())
			return fail(error, where + ".svm_c or .svm_gamma is missing");
		out.svm_c = double(c);
		out.svm_gamma = double(g);
		const cv::FileNode sn = h["svm_scaling"];
		if (!sn.isMap())
			return fail(error, where + ".svm_scaling is missing");
		sn["lo"] >> out.scaling.lo;
		sn["hi"] >> out.scaling.hi;
		if (int(out.scaling.lo.size()) != length || int(out.scaling.hi.size()) != length)
			return fail(error, where + ".svm_scaling: lo and hi need " +
						   std::to_string(length) + " values each, have " +
						   std::to_string(out.scaling.lo.size()) + " and " +
						   std::to_string(out.scaling.hi.size()));
	}
	return true;
}

} // namespace

std::unique_ptr<HandClassifier> HandClassifier::load(const std::string &path, std::string *error)
{
	std::error_code ec;
	if (!std::filesystem::is_regular_file(path, ec)) {
		fail(error, path + ": no such model file");
		return nullptr;
	}
	std::unique_ptr<HandClassifier> c(new HandClassifier());
	Impl &impl = *c->impl_;
	try {
		cv::FileStorage fs(path, cv::FileStorage::READ);
		if (!fs.isOpened()) {
			fail(error, path + ": cannot read the model file");
			return nullptr;
		}
		const cv::FileNode h = fs[kHeaderNode];
		if (!h.isMap()) {
			fail(error, path + ": no " + std::string(kHeaderNode) +
					    " node (not a handtrack model file)");
			return nullptr;
		}
		int length = 0;
		if (!read_header(h, path + ": " + kHeaderNode, impl, length, error))
			return nullptr;

		const cv::FileNode m = fs[kModelNode];
		if (!m.isMap()) {
			fail(error, path + ": " + kModelNode + " node is missing");
			return nullptr;
		}
		cv::Ptr<cv::ml::StatModel> model;
		if (impl.spec.kind == ClassifierKind::RandomForest) {
			impl.forest = cv::ml::RTrees::create();
			impl.forest->read(m);
			model = impl.forest;
		} else {
			impl.svm = cv::ml::SVM::create();
			impl.svm->read(m);
			model = impl.svm;
		}
		if (!model->isTrained() || !model->isClassifier() ||
		    model->getVarCount() != length) {
			fail(error, path + ": " + kModelNode + " is not a trained " +
					    std::string(to_string(impl.spec.kind)) +
					    " classifier of " + std::to_string(length) +
					    " features");
			return nullptr;
		}
		// What OpenCV's forest holds beyond the votes (and its vectors' spare
		// capacity) is 5 MB of the daemon's heap with the shipped model.
		if (impl.forest && impl.compact.build(*impl.forest))
			impl.forest.release();
	} catch (const cv::Exception &e) {
		fail(error, path + ": unreadable model file: OpenCV: " + e.what());
		return nullptr;
	}
	return c;
}

} // namespace handtrack
