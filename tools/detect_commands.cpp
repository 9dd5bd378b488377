#include "detect_commands.hpp"

#include "handtrack/detector_training.hpp"
#include "handtrack/hand_classifier.hpp"
#include "handtrack/patch_dataset.hpp"

#include "terminal.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>

#include <unistd.h>

namespace fs = std::filesystem;

namespace handtrack
{

namespace
{

int fail(const std::string &message)
{
	std::fprintf(stderr, "handtrack: %s\n", message.c_str());
	return 1;
}

struct TrainOptions {
	std::string data, out;
	std::string classifier = "rf", lbp = "elbp", features = "global", skin = "on";
	int trees = 100, depth = 50, split_variables = 64, min_samples = 2;
	int svm_folds = 5, svm_grid_samples = 3000;
	Augmentation augment;
	unsigned seed = 1;
};

struct EvalOptions {
	std::string model, data, json;
};

struct CompareOptions {
	std::string data, markdown, json;
	bool thesis_only = false;
	// The SVM grid search here runs 36 times: a smaller sample and fewer folds
	// than `train` uses keep the whole table under half an hour on 2 cores.
	int svm_grid_samples = 1500, svm_folds = 3;
	std::string resume; // a previous run's --json: its rows are taken, not retrained
};

struct State {
	CLI::App *train = nullptr, *eval = nullptr, *compare = nullptr;
	TrainOptions train_options;
	EvalOptions eval_options;
	CompareOptions compare_options;
};
State &state()
{
	static State s;
	return s;
}

bool parse_spec(const TrainOptions &o, FeatureSpec &f, ClassifierSpec &c, std::string &error)
{
	if (!parse_lbp_variant(o.lbp, f.lbp)) {
		error = "--lbp '" + o.lbp + "': expected olbp, elbp or ulbp";
		return false;
	}
	if (!parse_feature_form(o.features, f.form)) {
		error = "--features '" + o.features + "': expected image, local or global";
		return false;
	}
	if (o.skin != "on" && o.skin != "off") {
		error = "--skin-filter '" + o.skin + "': expected on or off";
		return false;
	}
	f.skin_filter = o.skin == "on";
	if (!parse_classifier_kind(o.classifier, c.kind)) {
		error = "--classifier '" + o.classifier + "': expected rf or svm";
		return false;
	}
	c.trees = o.trees;
	c.depth = o.depth;
	c.split_variables = o.split_variables;
	c.min_samples = o.min_samples;
	c.svm_folds = o.svm_folds;
	c.svm_grid_samples = o.svm_grid_samples;
	const TrainOptions defaults;
	if (c.kind == ClassifierKind::Svm &&
	    (o.trees != defaults.trees || o.depth != defaults.depth ||
	     o.split_variables != defaults.split_variables ||
	     o.min_samples != defaults.min_samples)) {
		error = "--trees, --depth, --split-variables and --min-samples are for "
			"--classifier rf";
		return false;
	}
	if (c.kind == ClassifierKind::RandomForest &&
	    (o.svm_folds != defaults.svm_folds ||
	     o.svm_grid_samples != defaults.svm_grid_samples)) {
		error = "--svm-folds and --svm-grid-samples are for --classifier svm";
		return false;
	}
	const auto ends_with = [&](const std::string &suffix) {
		return o.out.size() > suffix.size() &&
		       o.out.compare(o.out.size() - suffix.size(), suffix.size(), suffix) == 0;
	};
	if (!ends_with(".yml") && !ends_with(".yml.gz")) {
		error = "--out '" + o.out + "': a model file ends in .yml or .yml.gz";
		return false;
	}
	// Found now, not after minutes of training.
	const fs::path dir = fs::absolute(fs::path(o.out)).parent_path();
	if (!fs::is_directory(dir) || ::access(dir.c_str(), W_OK) != 0) {
		error = "--out '" + o.out + "': cannot write into '" + dir.string() + "'";
		return false;
	}
	c.seed = o.seed;
	return true;
}

// Builds the patch set with progress and prints its sizes.
bool load_set(const std::string &data, PatchSet &set, Progress &progress, std::string &error)
{
	if (!build_patch_set(data, set, &error, [&](double f) {
		    progress.update("patch set: " + std::to_string(int(f * 100)) + " % of images");
	    }))
		return false;
	progress.done();
	const PatchKind kinds[] = {PatchKind::Hand, PatchKind::Face, PatchKind::Skin,
				   PatchKind::Clutter};
	std::fprintf(stderr, "patch set from %s:", data.c_str());
	for (bool test : {false, true}) {
		std::fprintf(stderr, "  %s", test ? "test" : "train");
		for (PatchKind k : kinds)
			std::fprintf(stderr, " %s %d", std::string(to_string(k)).c_str(),
				     set.count(test, k));
	}
	std::fprintf(stderr, "\n");
	return true;
}

ProgressFn progress_fn(Progress &progress)
{
	return [&progress](std::string_view what, double f) {
		progress.update(std::string(what) + ": " + std::to_string(int(f * 100)) + " %");
	};
}

int train_command(const TrainOptions &o)
{
	FeatureSpec fspec;
	ClassifierSpec cspec;
	std::string error;
	if (!parse_spec(o, fspec, cspec, error))
		return fail(error);
	Progress progress(stderr_is_terminal());
	PatchSet set;
	if (!load_set(o.data, set, progress, error))
		return fail(error);
	FeatureRows rows;
	if (!extract_rows(set, false, fspec, o.augment, rows, &error, [&](double f) {
		    progress.update("features " + describe(fspec) + ": " +
				    std::to_string(int(f * 100)) + " %");
	    }))
		return fail(error);
	progress.done();
	const auto started = std::chrono::steady_clock::now();
	auto model = HandClassifier::train(fspec, cspec, rows.rows, rows.labels,
					   progress_fn(progress), &error);
	progress.done();
	if (!model)
		return fail(error);
	if (!model->save(o.out, &error))
		return fail(error);
	const DetectionScore train_score = score_rows(*model, rows);
	std::printf(
		"trained %s %s on %d rows in %.1f s (training accuracy %.4f); wrote %s\n",
		std::string(to_string(cspec.kind)).c_str(), describe(fspec).c_str(), rows.rows.rows,
		std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count(),
		train_score.accuracy(), o.out.c_str());
	return 0;
}

// A ratio with nothing to count (no hand held out, nothing called a hand) is
// undefined: null in JSON, "n/a" in print, never a 0 that looks like a score.
nlohmann::json ratio_json(int num, int den)
{
	return den ? nlohmann::json(double(num) / den) : nlohmann::json(nullptr);
}

std::string ratio_text(int num, int den)
{
	char buf[32];
	if (!den)
		return "n/a";
	std::snprintf(buf, sizeof buf, "%.4f", double(num) / den);
	return buf;
}

nlohmann::json score_json(const DetectionScore &s)
{
	return {{"accuracy", ratio_json(s.tp + s.tn, s.total())},
		{"precision", ratio_json(s.tp, s.tp + s.fp)},
		{"recall", ratio_json(s.tp, s.tp + s.fn)},
		{"tp", s.tp},
		{"fp", s.fp},
		{"tn", s.tn},
		{"fn", s.fn}};
}

int detect_eval_command(const EvalOptions &o)
{
	std::string error;
	auto model = HandClassifier::load(o.model, &error);
	if (!model)
		return fail(error);
	Progress progress(stderr_is_terminal());
	PatchSet set;
	if (!load_set(o.data, set, progress, error))
		return fail(error);
	FeatureRows rows;
	if (!extract_rows(
		    set, true, model->features(), Augmentation{}, rows, &error, [&](double f) {
			    progress.update("features: " + std::to_string(int(f * 100)) + " %");
		    }))
		return fail(error);
	progress.done();
	const DetectionScore s = score_rows(*model, rows);
	std::printf("model %s: %s %s, held-out split of %s (%d samples)\n", o.model.c_str(),
		    std::string(to_string(model->spec().kind)).c_str(),
		    describe(model->features()).c_str(), o.data.c_str(), s.total());
	std::printf("                 predicted hand  predicted not\n");
	std::printf("  hand           %14d  %13d\n", s.tp, s.fn);
	std::printf("  not hand       %14d  %13d\n", s.fp, s.tn);
	std::printf("accuracy %s  precision %s  recall %s\n",
		    ratio_text(s.tp + s.tn, s.total()).c_str(),
		    ratio_text(s.tp, s.tp + s.fp).c_str(), ratio_text(s.tp, s.tp + s.fn).c_str());
	if (s.total() == 0)
		std::fprintf(stderr, "handtrack: warning: the held-out split of %s is empty\n",
			     o.data.c_str());
	if (!o.json.empty()) {
		std::ofstream f(o.json);
		if (!(f << score_json(s).dump(2) << "\n"))
			return fail("cannot write --json file '" + o.json + "'");
	}
	return 0;
}

// The thesis' Table 6.4: estimated probability of a correct prediction per
// combination (classifier, filtering, features, LBP), in its rank order.
struct ThesisRow {
	ClassifierKind classifier;
	bool skin;
	FeatureForm form;
	LbpVariant lbp;
	double value;
};
const std::vector<ThesisRow> &thesis_table()
{
	using C = ClassifierKind;
	using F = FeatureForm;
	using L = LbpVariant;
	constexpr C RF = C::RandomForest, SVM = C::Svm;
	static const std::vector<ThesisRow> t = {
		{RF, true, F::Global, L::Extended, 0.723},
		{RF, true, F::Global, L::Uniform, 0.70578},
		{RF, true, F::Global, L::Original, 0.70302},
		{SVM, true, F::Global, L::Extended, 0.69048},
		{SVM, true, F::Global, L::Original, 0.67389},
		{SVM, false, F::Global, L::Extended, 0.66922},
		{RF, true, F::Local, L::Extended, 0.65965},
		{RF, true, F::Local, L::Original, 0.65838},
		{RF, false, F::Global, L::Extended, 0.65668},
		{RF, true, F::Local, L::Uniform, 0.65625},
		{SVM, false, F::Global, L::Uniform, 0.6469},
		{RF, false, F::Global, L::Original, 0.64094},
		{RF, false, F::Global, L::Uniform, 0.64052},
		{RF, false, F::Local, L::Uniform, 0.63159},
		{RF, false, F::Local, L::Extended, 0.62946},
		{RF, false, F::Local, L::Original, 0.6233},
		{SVM, true, F::Global, L::Uniform, 0.62245},
		{SVM, false, F::Global, L::Original, 0.61777},
		{SVM, true, F::Local, L::Extended, 0.60374},
		{SVM, false, F::Image, L::Uniform, 0.60332},
		{RF, false, F::Image, L::Extended, 0.60098},
		{SVM, true, F::Local, L::Uniform, 0.59949},
		{RF, true, F::Image, L::Extended, 0.59779},
		{RF, false, F::Image, L::Original, 0.59609},
		{RF, true, F::Image, L::Original, 0.59247},
		{SVM, true, F::Image, L::Uniform, 0.59056},
		{RF, false, F::Image, L::Uniform, 0.58503},
		{SVM, true, F::Local, L::Original, 0.57207},
		{SVM, false, F::Image, L::Original, 0.56611},
		{SVM, false, F::Local, L::Extended, 0.56526},
		{SVM, false, F::Image, L::Extended, 0.56441},
		{SVM, false, F::Local, L::Uniform, 0.56144},
		{RF, true, F::Image, L::Uniform, 0.55527},
		{SVM, true, F::Image, L::Original, 0.51892},
		{SVM, false, F::Local, L::Original, 0.51658},
		{SVM, true, F::Image, L::Extended, 0.51594},
	};
	return t;
}

struct CompareRow {
	std::string name;
	ClassifierSpec classifier;
	FeatureSpec features;
	Augmentation augment;
	int thesis_rank = 0; // 1-based, 0 = not in the thesis
	double thesis_value = 0.0;
	DetectionScore score;
	double seconds = 0.0;
};

std::string row_name(const ClassifierSpec &c, const FeatureSpec &f)
{
	return std::string(c.kind == ClassifierKind::RandomForest ? "RF" : "SVM") + " " +
	       describe(f);
}

std::string seconds_text(double seconds)
{
	char buf[32];
	if (seconds < 0)
		return "-"; // resumed from a run that did not record it
	std::snprintf(buf, sizeof buf, "%.1f", seconds);
	return buf;
}

// Spearman's rank correlation of two rankings without ties (1 = the same order).
double spearman(const std::vector<int> &a, const std::vector<int> &b)
{
	const double n = double(a.size());
	double d2 = 0.0;
	for (size_t i = 0; i < a.size(); ++i)
		d2 += double(a[i] - b[i]) * double(a[i] - b[i]);
	return 1.0 - 6.0 * d2 / (n * (n * n - 1.0));
}

// Where our ranking of the 36 agrees with the thesis' and where it differs: the
// mean accuracy of each level of each factor, ours beside the thesis' (its
// estimated probability of a correct prediction), and the rank correlation.
void write_factor_summary(std::ostringstream &o, const std::vector<CompareRow> &rows,
			  std::map<int, int> &our_rank)
{
	struct Level {
		std::string factor, level;
		std::function<bool(const CompareRow &)> has;
	};
	using C = ClassifierKind;
	using F = FeatureForm;
	using L = LbpVariant;
	const std::vector<Level> levels = {
		{"classifier", "RF",
		 [](const CompareRow &r) { return r.classifier.kind == C::RandomForest; }},
		{"classifier", "SVM",
		 [](const CompareRow &r) { return r.classifier.kind == C::Svm; }},
		{"skin filter", "on", [](const CompareRow &r) { return r.features.skin_filter; }},
		{"skin filter", "off", [](const CompareRow &r) { return !r.features.skin_filter; }},
		{"features", "global",
		 [](const CompareRow &r) { return r.features.form == F::Global; }},
		{"features", "local",
		 [](const CompareRow &r) { return r.features.form == F::Local; }},
		{"features", "image",
		 [](const CompareRow &r) { return r.features.form == F::Image; }},
		{"LBP", "olbp", [](const CompareRow &r) { return r.features.lbp == L::Original; }},
		{"LBP", "elbp", [](const CompareRow &r) { return r.features.lbp == L::Extended; }},
		{"LBP", "ulbp", [](const CompareRow &r) { return r.features.lbp == L::Uniform; }},
	};
	o << "\n## Ours against the thesis, factor by factor\n\n"
	  << "Mean over the combinations with that level (12 or 18 of the 36).\n\n"
	  << "| factor | level | our mean accuracy | thesis mean |\n| --- | --- | --- | --- |\n";
	char buf[160];
	for (const Level &l : levels) {
		double ours = 0.0, theirs = 0.0;
		int n = 0;
		for (const CompareRow &r : rows)
			if (r.thesis_rank && l.has(r)) {
				ours += r.score.accuracy();
				theirs += r.thesis_value;
				++n;
			}
		std::snprintf(buf, sizeof buf, "| %s | %s | %.4f | %.4f |\n", l.factor.c_str(),
			      l.level.c_str(), ours / n, theirs / n);
		o << buf;
	}
	std::vector<int> a, b;
	std::string top;
	for (size_t i = 0; i < rows.size(); ++i)
		if (rows[i].thesis_rank) {
			a.push_back(our_rank[int(i)]);
			b.push_back(rows[i].thesis_rank);
		}
	std::snprintf(buf, sizeof buf,
		      "\nSpearman's rank correlation between our order of the 36 and the thesis': "
		      "%.3f.\n",
		      spearman(a, b));
	o << buf;
}

void write_markdown(const std::string &path, const CompareOptions &options, const PatchSet &set,
		    const std::vector<CompareRow> &rows, std::string &error)
{
	const std::string &data = options.data;
	std::ostringstream o;
	o << "# Hand detection: the thesis' Table 6.4 redone on our data\n\n"
	  << "Generated by `handtrack detect-compare --data " << data << " --markdown " << path
	  << "` (do not edit by hand).\n\n";
	o << "Patch set (`src/patch_dataset.cpp`), split by source image:\n\n"
	  << "| split | hands | faces | skin regions | clutter | all |\n"
	  << "| --- | --- | --- | --- | --- | --- |\n";
	for (bool test : {false, true}) {
		int all = 0;
		o << "| " << (test ? "held-out test" : "train");
		for (PatchKind k :
		     {PatchKind::Hand, PatchKind::Face, PatchKind::Skin, PatchKind::Clutter}) {
			o << " | " << set.count(test, k);
			all += set.count(test, k);
		}
		o << " | " << all << " |\n";
	}
	o << "\nEach row is trained on the train split and scored on the held-out split; "
	     "hand is the positive class. Random forests: 100 trees, at most 64 variables per "
	     "split, depth 50 asked (OpenCV 4.6 caps it at 25). SVM: RBF kernel, features "
	     "scaled to [-1, 1], C and gamma by "
	  << options.svm_folds << "-fold cross-validated grid search (C 2^-5..2^15, gamma "
	  << "2^-15..2^3, steps of 2^2) on " << options.svm_grid_samples
	  << " stratified training rows, then trained on all. *Thesis* is the thesis' estimated "
	     "probability of a "
	     "correct prediction for the same combination (its Table 6.4) and its rank there; "
	     "*rank* is our rank by accuracy among the 36.\n\n";
	std::vector<int> order;
	for (size_t i = 0; i < rows.size(); ++i)
		if (rows[i].thesis_rank > 0)
			order.push_back(int(i));
	std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
		return rows[size_t(a)].score.accuracy() > rows[size_t(b)].score.accuracy();
	});
	std::map<int, int> our_rank;
	for (size_t r = 0; r < order.size(); ++r)
		our_rank[order[r]] = int(r) + 1;
	o << "| classifier | skin filter | features | LBP | accuracy | precision | recall | rank | "
	     "thesis | thesis rank | train s |\n"
	  << "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
	char buf[256];
	for (size_t i = 0; i < rows.size(); ++i) {
		const CompareRow &r = rows[i];
		if (r.thesis_rank == 0)
			continue;
		std::snprintf(buf, sizeof buf,
			      "| %s | %s | %s | %s | %.4f | %.4f | %.4f | %d | %.3f | %d | %s |\n",
			      r.classifier.kind == ClassifierKind::RandomForest ? "RF" : "SVM",
			      r.features.skin_filter ? "on" : "off",
			      std::string(to_string(r.features.form)).c_str(),
			      std::string(to_string(r.features.lbp)).c_str(), r.score.accuracy(),
			      r.score.precision(), r.score.recall(), our_rank[int(i)],
			      r.thesis_value, r.thesis_rank, seconds_text(r.seconds).c_str());
		o << buf;
	}
	if (order.size() == thesis_table().size())
		write_factor_summary(o, rows, our_rank);
	bool extras = false;
	for (const CompareRow &r : rows)
		extras |= r.thesis_rank == 0;
	if (extras) {
		o << "\n## Past the thesis\n\n"
		  << "| detector | accuracy | precision | recall | tp | fp | tn | fn | train s |\n"
		  << "| --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
		for (const CompareRow &r : rows) {
			if (r.thesis_rank)
				continue;
			std::snprintf(buf, sizeof buf,
				      "| %s | %.4f | %.4f | %.4f | %d | %d | %d | %d | %s |\n",
				      r.name.c_str(), r.score.accuracy(), r.score.precision(),
				      r.score.recall(), r.score.tp, r.score.fp, r.score.tn,
				      r.score.fn, seconds_text(r.seconds).c_str());
			o << buf;
		}
	}
	std::ofstream f(path);
	if (!(f << o.str()))
		error = "cannot write --markdown file '" + path + "'";
}

std::vector<CompareRow> compare_rows(bool thesis_only, int svm_grid_samples, int svm_folds)
{
	std::vector<CompareRow> rows;
	const auto &t = thesis_table();
	// Table order: classifier, filtering, features, LBP (the thesis' factor order).
	for (ClassifierKind c : {ClassifierKind::RandomForest, ClassifierKind::Svm})
		for (bool skin : {true, false})
			for (FeatureForm f :
			     {FeatureForm::Global, FeatureForm::Local, FeatureForm::Image})
				for (LbpVariant l : {LbpVariant::Original, LbpVariant::Extended,
						     LbpVariant::Uniform}) {
					CompareRow r;
					r.classifier.kind = c;
					r.classifier.svm_grid_samples = svm_grid_samples;
					r.classifier.svm_folds = svm_folds;
					r.features = FeatureSpec{l, f, skin};
					r.name = row_name(r.classifier, r.features);
					for (size_t k = 0; k < t.size(); ++k)
						if (t[k].classifier == c && t[k].skin == skin &&
						    t[k].form == f && t[k].lbp == l) {
							r.thesis_rank = int(k) + 1;
							r.thesis_value = t[k].value;
						}
					rows.push_back(r);
				}
	if (thesis_only)
		return rows;
	// Past the thesis (ARCHITECTURE.md, "The detector"): each measured here.
	auto extra = [&](const std::string &name, FeatureSpec f, ClassifierSpec c,
			 Augmentation augment) {
		CompareRow r;
		r.name = name;
		r.features = f;
		r.classifier = c;
		r.augment = augment;
		rows.push_back(r);
	};
	ClassifierSpec big;
	big.trees = 300;
	big.split_variables = 128;
	const FeatureSpec elbp{LbpVariant::Extended, FeatureForm::Global, true};
	const FeatureSpec olbp_local{LbpVariant::Original, FeatureForm::Local, true};
	extra("RF elbp-global-skin, mirrored training copies", elbp, ClassifierSpec{},
	      Augmentation{true, 0});
	extra("RF 300 trees, 128 split variables, elbp-global-skin", elbp, big, Augmentation{});
	extra("RF elbp-global-skin, mirrored + 2 degraded copies", elbp, ClassifierSpec{},
	      Augmentation{true, 2});
	extra("RF olbp-local-skin, mirrored + 2 degraded copies", olbp_local, ClassifierSpec{},
	      Augmentation{true, 2});
	ClassifierSpec shipped;
	shipped.min_samples = 10;
	extra("RF elbp-global-skin, mirrored + 2 degraded copies, nodes of 10+ rows (shipped)",
	      elbp, shipped, Augmentation{true, 2});
	return rows;
}

int detect_compare_command(const CompareOptions &o)
{
	std::string error;
	Progress progress(stderr_is_terminal());
	PatchSet set;
	if (!load_set(o.data, set, progress, error))
		return fail(error);
	std::vector<CompareRow> rows = compare_rows(o.thesis_only, o.svm_grid_samples, o.svm_folds);
	std::map<std::string, nlohmann::json> resumed;
	if (!o.resume.empty()) {
		std::ifstream in(o.resume);
		nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
		if (!in || j.is_discarded() || !j.is_array())
			return fail("--resume '" + o.resume + "': not a detect-compare JSON file");
		for (const nlohmann::json &e : j) {
			if (!e.is_object() || !e.contains("name") || !e["name"].is_string())
				return fail("--resume '" + o.resume + "': an entry without a name");
			for (const char *k : {"tp", "fp", "tn", "fn"})
				if (!e.contains(k) || !e[k].is_number_integer())
					return fail("--resume '" + o.resume +
						    "': " + e["name"].get<std::string>() +
						    " has no integer " + k);
			resumed[e["name"].get<std::string>()] = e;
		}
	}

	// Feature rows are shared by every row with the same spec and augmentation.
	std::map<std::string, std::pair<FeatureRows, FeatureRows>> cache;
	auto train_row = [&](CompareRow &r, const std::string &tag) {
		const std::string key = describe(r.features) + "+" +
					std::to_string(r.augment.mirror) + "+" +
					std::to_string(r.augment.degraded);
		if (!cache.count(key)) {
			auto &[train, test] = cache[key];
			auto fp = [&](double f) {
				progress.update(tag + ": features " + std::to_string(int(f * 100)) +
						" %");
			};
			if (!extract_rows(set, false, r.features, r.augment, train, &error, fp) ||
			    !extract_rows(set, true, r.features, Augmentation{}, test, &error, fp))
				return false;
		}
		const auto &[train, test] = cache[key];
		const auto started = std::chrono::steady_clock::now();
		auto model = HandClassifier::train(
			r.features, r.classifier, train.rows, train.labels,
			[&](std::string_view what, double f) {
				progress.update(tag + ": " + std::string(what) + " " +
						std::to_string(int(f * 100)) + " %");
			},
			&error);
		if (!model) {
			error = r.name + ": " + error;
			return false;
		}
		r.seconds =
			std::chrono::duration<double>(std::chrono::steady_clock::now() - started)
				.count();
		r.score = score_rows(*model, test);
		progress.done();
		return true;
	};

	for (size_t i = 0; i < rows.size(); ++i) {
		CompareRow &r = rows[i];
		const std::string tag = "[" + std::to_string(i + 1) + "/" +
					std::to_string(rows.size()) + "] " + r.name;
		if (const auto it = resumed.find(r.name); it != resumed.end()) {
			const nlohmann::json &e = it->second;
			r.score = DetectionScore{e["tp"].get<int>(), e["fp"].get<int>(),
						 e["tn"].get<int>(), e["fn"].get<int>()};
			r.seconds = e.contains("seconds") && e["seconds"].is_number()
					    ? e["seconds"].get<double>()
					    : -1.0;
		} else if (!train_row(r, tag)) {
			return fail(error);
		}
		std::printf("%-60s accuracy %.4f precision %.4f recall %.4f (%s s)\n",
			    r.name.c_str(), r.score.accuracy(), r.score.precision(),
			    r.score.recall(), seconds_text(r.seconds).c_str());
		std::fflush(stdout);
		if (!o.markdown.empty()) {
			// Rewritten after each row, so a long run shows its progress.
			std::vector<CompareRow> done(rows.begin(), rows.begin() + long(i) + 1);
			write_markdown(o.markdown, o, set, done, error);
			if (!error.empty())
				return fail(error);
		}
	}
	if (!o.json.empty()) {
		nlohmann::json j = nlohmann::json::array();
		for (const CompareRow &r : rows) {
			nlohmann::json e = score_json(r.score);
			e["name"] = r.name;
			e["thesis_rank"] = r.thesis_rank;
			if (r.seconds >= 0)
				e["seconds"] = r.seconds;
			j.push_back(e);
		}
		std::ofstream f(o.json);
		if (!(f << j.dump(2) << "\n"))
			return fail("cannot write --json file '" + o.json + "'");
	}
	return 0;
}

} // namespace

void add_detect_commands(CLI::App &app)
{
	State &s = state();
	TrainOptions &t = s.train_options;
	s.train = app.add_subcommand("train", "Train the hand/non-hand detector on the patch set");
	s.train->add_option("--data", t.data, "The shared data folder (../shared/data)")
		->required();
	s.train->add_option("--out", t.out, "Model file to write (.yml or .yml.gz)")->required();
	s.train->add_option("--classifier", t.classifier, "rf or svm")->capture_default_str();
	s.train->add_option("--lbp", t.lbp, "olbp, elbp or ulbp")->capture_default_str();
	s.train->add_option("--features", t.features, "image, local or global")
		->capture_default_str();
	s.train->add_option("--skin-filter", t.skin, "on or off")->capture_default_str();
	s.train->add_option("--trees", t.trees, "Random forest: trees")
		->capture_default_str()
		->check(CLI::Range(1, 10000));
	s.train->add_option("--depth", t.depth, "Random forest: maximum depth")
		->capture_default_str()
		->check(CLI::Range(1, 1000));
	s.train->add_option("--split-variables", t.split_variables,
			    "Random forest: variables tried per split")
		->capture_default_str()
		->check(CLI::Range(1, 100000));
	s.train->add_option("--min-samples", t.min_samples,
			    "Random forest: fewest rows a node needs to be split")
		->capture_default_str()
		->check(CLI::Range(1, 100000));
	s.train->add_option("--svm-folds", t.svm_folds, "SVM: folds of the grid search")
		->capture_default_str()
		->check(CLI::Range(2, 20));
	s.train->add_option("--svm-grid-samples", t.svm_grid_samples,
			    "SVM: training rows in the cross-validated grid search")
		->capture_default_str()
		->check(CLI::Range(50, 1000000));
	s.train->add_flag("--mirror", t.augment.mirror,
			  "Add a left-right mirrored copy of each sample");
	s.train->add_option("--degraded", t.augment.degraded,
			    "Add N copies of each sample shrunk and blurred as the tracker sees "
			    "hands")
		->capture_default_str()
		->check(CLI::Range(0, 16));
	s.train->add_option("--seed", t.seed, "Random seed")->capture_default_str();

	EvalOptions &e = s.eval_options;
	s.eval = app.add_subcommand(
		"detect-eval", "Score a detector model on the held-out split of the patch set");
	s.eval->add_option("--model", e.model, "Model file (handtrack train)")->required();
	s.eval->add_option("--data", e.data, "The shared data folder (../shared/data)")->required();
	s.eval->add_option("--json", e.json, "Write the scores as JSON to this file");

	CompareOptions &c = s.compare_options;
	s.compare = app.add_subcommand(
		"detect-compare",
		"Train and score every combination of the thesis' Table 6.4, and the extras");
	s.compare->add_option("--data", c.data, "The shared data folder (../shared/data)")
		->required();
	s.compare->add_option("--markdown", c.markdown, "Write the table to this file");
	s.compare->add_option("--json", c.json, "Write the scores as JSON to this file");
	s.compare->add_flag("--thesis-only", c.thesis_only, "Only the thesis' 36 combinations");
	s.compare->add_option("--resume", c.resume,
			      "Take the rows of this earlier --json instead of retraining them");
	s.compare
		->add_option("--svm-grid-samples", c.svm_grid_samples,
			     "SVM: rows in the cross-validated grid search")
		->capture_default_str()
		->check(CLI::Range(50, 1000000));
	s.compare->add_option("--svm-folds", c.svm_folds, "SVM: folds of the grid search")
		->capture_default_str()
		->check(CLI::Range(2, 20));
}

int run_detect_commands()
{
	State &s = state();
	if (s.train && *s.train)
		return train_command(s.train_options);
	if (s.eval && *s.eval)
		return detect_eval_command(s.eval_options);
	if (s.compare && *s.compare)
		return detect_compare_command(s.compare_options);
	return -1;
}

} // namespace handtrack
