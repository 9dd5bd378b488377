// `handtrack train` and `handtrack detect-eval` as a user runs them: the built binary on a small
// data folder of symbolic links to real files (so each run takes a second or two, not the full
// data's minute), its model read back with HandClassifier::load, its scores checked against the
// held-out counts the test takes from build_patch_set itself, its reproducibility, and its
// refusals of bad options. Skipped when the shared data is absent.
#include "daemon_harness.hpp"

#include "handtrack/hand_classifier.hpp"
#include "handtrack/patch_dataset.hpp"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>

extern char **environ;

using namespace handtrack;
namespace fs = std::filesystem;

namespace
{

using handtrack::test::data_dir;
using handtrack::test::TempDir;

// How much of the real data the small folder links to. The first names in sorted order of
// each folder, so the folder is the same on every run; on the shared data these give both
// splits hands and non-hands (checked in SetUp, since the split is a hash of the names).
constexpr int kAslTrainImages = 30;
constexpr int kAslValidImages = 5;
constexpr int kAslTestImages = 5;
constexpr int kDigitFolders = 3; // 0, 1, 2; the other seven are empty
constexpr int kDigitImages = 15;
constexpr int kNegativeImages = 4;
constexpr int kTrees = 10;

std::string read_text(const fs::path &path)
{
	std::ifstream in(path);
	std::ostringstream s;
	s << in.rdbuf();
	return s.str();
}

struct ToolResult {
	int exit_code = -1; // -1: did not exit normally (killed by a signal, or not started)
	std::string out, err;
};

// Runs the built tool with these arguments (no shell), stdout and stderr each to a file in
// dir; tag keeps the files of different runs apart.
ToolResult run_tool(const std::vector<std::string> &args, const fs::path &dir,
		    const std::string &tag)
{
	const fs::path out = dir / (tag + ".stdout"), err = dir / (tag + ".stderr");
	std::vector<std::string> words = args;
	words.insert(words.begin(), HANDTRACK_TOOL);
	std::vector<char *> argv;
	for (std::string &w : words)
		argv.push_back(w.data());
	argv.push_back(nullptr);
	posix_spawn_file_actions_t actions;
	posix_spawn_file_actions_init(&actions);
	posix_spawn_file_actions_addopen(&actions, 1, out.c_str(), O_WRONLY | O_CREAT | O_TRUNC,
					 0644);
	posix_spawn_file_actions_addopen(&actions, 2, err.c_str(), O_WRONLY | O_CREAT | O_TRUNC,
					 0644);
	pid_t pid = -1;
	const int spawned =
		posix_spawn(&pid, HANDTRACK_TOOL, &actions, nullptr, argv.data(), environ);
	posix_spawn_file_actions_destroy(&actions);
	ToolResult r;
	if (spawned != 0)
		return r;
	int status = 0;
	if (::waitpid(pid, &status, 0) == pid && WIFEXITED(status))
		r.exit_code = WEXITSTATUS(status);
	r.out = read_text(out);
	r.err = read_text(err);
	return r;
}

std::string describe_run(const ToolResult &r)
{
	return "exit " + std::to_string(r.exit_code) + "\nstdout:\n" + r.out + "stderr:\n" + r.err;
}

// The first n image names of a folder in byte order (std::string's <, as ls with LC_ALL=C).
std::vector<std::string> first_names(const fs::path &dir, int n)
{
	std::vector<std::string> names;
	for (const fs::directory_entry &e : fs::directory_iterator(dir))
		if (e.is_regular_file())
			names.push_back(e.path().filename().string());
	std::sort(names.begin(), names.end());
	if (int(names.size()) > n)
		names.resize(size_t(n));
	return names;
}

void link_file(const fs::path &target, const fs::path &link_path)
{
	fs::create_directories(link_path.parent_path());
	fs::create_symlink(fs::absolute(target), link_path);
}

// The small data folder: the real layout, symbolic links to real files, no videos/.
void build_small_folder(const fs::path &real, const fs::path &small)
{
	const fs::path asl = fs::path("hands") / "asl_letters";
	const std::pair<const char *, int> splits[] = {
		{"train", kAslTrainImages}, {"valid", kAslValidImages}, {"test", kAslTestImages}};
	for (const auto &[split, n] : splits) {
		const fs::path images = asl / split / "images", labels = asl / split / "labels";
		fs::create_directories(small / images);
		fs::create_directories(small / labels);
		for (const std::string &name : first_names(real / images, n)) {
			const std::string label = fs::path(name).stem().string() + ".txt";
			link_file(real / images / name, small / images / name);
			link_file(real / labels / label, small / labels / label);
		}
	}
	const fs::path digits = fs::path("hands") / "sign_digits";
	for (int d = 0; d < 10; ++d) {
		const fs::path folder = digits / std::to_string(d);
		fs::create_directories(small / folder);
		if (d >= kDigitFolders)
			continue;
		for (const std::string &name : first_names(real / folder, kDigitImages))
			link_file(real / folder / name, small / folder / name);
	}
	fs::create_directories(small / "negatives");
	// basketball1,2 are left out by the builder; they sort after the four taken here.
	for (const std::string &name : first_names(real / "negatives", kNegativeImages))
		link_file(real / "negatives" / name, small / "negatives" / name);
}

struct Counts {
	int samples = 0, hands = 0;
};

Counts count_split(const PatchSet &set, bool test)
{
	Counts c;
	for (const PatchSample &s : set.samples)
		if (s.test == test) {
			++c.samples;
			c.hands += s.hand();
		}
	return c;
}

// "trained KIND FEATURES on N rows ...; wrote OUT": N, or nullopt when the line is not there.
std::optional<int> trained_rows(const std::string &out, const std::string &kind,
				const std::string &features, const std::string &model)
{
	const std::regex line("trained " + kind + " " + features +
			      " on ([0-9]+) rows in [0-9.]+ s \\(training accuracy "
			      "[01]\\.[0-9]{4}\\); wrote (.*)\n");
	std::smatch m;
	if (!std::regex_search(out, m, line) || m[2].str() != model)
		return std::nullopt;
	return std::stoi(m[1].str());
}

class DetectTools : public ::testing::Test
{
protected:
	static void SetUpTestSuite()
	{
		const fs::path real = data_dir();
		for (const char *dir : {"hands/asl_letters", "hands/sign_digits", "negatives"})
			if (!fs::is_directory(real / dir)) {
				skip_ = "real data not found at " + (real / dir).string() +
					"; set HANDTRACK_DATA";
				return;
			}
		tmp_ = std::make_unique<TempDir>();
		if (tmp_->path().empty()) {
			setup_error_ = "cannot create a temporary directory";
			return;
		}
		small_ = fs::path(tmp_->path()) / "data";
		build_small_folder(real, small_);
		std::string error;
		if (!build_patch_set(small_, set_, &error))
			setup_error_ = "build_patch_set(" + small_.string() + "): " + error;
	}
	static void TearDownTestSuite() { tmp_.reset(); }

	void SetUp() override
	{
		if (!skip_.empty())
			GTEST_SKIP() << skip_;
		ASSERT_TRUE(setup_error_.empty()) << setup_error_;
		ASSERT_TRUE(fs::exists(HANDTRACK_TOOL)) << HANDTRACK_TOOL;
		// Both splits need both classes, or the scores below prove little.
		for (bool test : {false, true}) {
			const Counts c = count_split(set_, test);
			ASSERT_GT(c.hands, 0) << "split test=" << test;
			ASSERT_GT(c.samples - c.hands, 0) << "split test=" << test;
		}
	}

	static fs::path dir() { return fs::path(tmp_->path()); }
	static const fs::path &small() { return small_; }

	static ToolResult run(const std::vector<std::string> &args, const std::string &tag)
	{
		return run_tool(args, dir(), tag);
	}

	// `train` with the defaults (and --trees), run once for the tests that need a model.
	static const ToolResult &default_training()
	{
		if (!default_training_)
			default_training_ =
				run({"train", "--data", small_.string(), "--out",
				     default_model().string(), "--trees", std::to_string(kTrees)},
				    "train-default");
		return *default_training_;
	}
	static fs::path default_model() { return dir() / "default.yml.gz"; }

	static inline std::string skip_, setup_error_;
	static inline std::unique_ptr<TempDir> tmp_;
	static inline fs::path small_;
	static inline PatchSet set_;
	static inline std::optional<ToolResult> default_training_;
};

TEST_F(DetectTools, TrainWritesAModelWithTheDefaultFeatures)
{
	const ToolResult &r = default_training();
	ASSERT_EQ(r.exit_code, 0) << describe_run(r);
	const std::optional<int> rows =
		trained_rows(r.out, "rf", "elbp-global-skin", default_model().string());
	ASSERT_TRUE(rows) << "no 'trained rf elbp-global-skin on N rows ...; wrote "
			  << default_model().string() << "' line in\n"
			  << r.out;
	EXPECT_EQ(*rows, count_split(set_, false).samples) << "one row per training sample";

	std::string error;
	const auto model = HandClassifier::load(default_model().string(), &error);
	ASSERT_NE(model, nullptr) << error;
	EXPECT_EQ(model->features().lbp, LbpVariant::Extended);
	EXPECT_EQ(model->features().form, FeatureForm::Global);
	EXPECT_TRUE(model->features().skin_filter);
	EXPECT_EQ(model->spec().kind, ClassifierKind::RandomForest);
	EXPECT_EQ(model->spec().trees, kTrees);
}

TEST_F(DetectTools, DetectEvalScoresTheHeldOutSplit)
{
	ASSERT_EQ(default_training().exit_code, 0) << describe_run(default_training());
	const fs::path json_path = dir() / "eval.json";
	const ToolResult r = run({"detect-eval", "--model", default_model().string(), "--data",
				  small().string(), "--json", json_path.string()},
				 "eval");
	ASSERT_EQ(r.exit_code, 0) << describe_run(r);

	nlohmann::json j;
	ASSERT_NO_THROW(j = nlohmann::json::parse(read_text(json_path))) << json_path;
	for (const char *key : {"accuracy", "precision", "recall", "tp", "fp", "tn", "fn"})
		ASSERT_TRUE(j.contains(key)) << "no " << key << " in " << j.dump();
	for (const char *key : {"tp", "fp", "tn", "fn"})
		ASSERT_TRUE(j[key].is_number_integer()) << key << " is " << j[key].dump();
	const int tp = j["tp"], fp = j["fp"], tn = j["tn"], fn = j["fn"];
	const Counts held_out = count_split(set_, true);
	const int total = tp + fp + tn + fn;
	EXPECT_EQ(total, held_out.samples);
	EXPECT_EQ(tp + fn, held_out.hands);
	EXPECT_EQ(j["accuracy"].get<double>(), double(tp + tn) / total);
	ASSERT_GT(tp + fp, 0) << "no sample called a hand: precision undefined";
	EXPECT_EQ(j["precision"].get<double>(), double(tp) / (tp + fp));
	EXPECT_EQ(j["recall"].get<double>(), double(tp) / (tp + fn));

	// The printed confusion matrix: rows are the truth, columns the prediction.
	std::smatch m;
	ASSERT_TRUE(std::regex_search(r.out, m, std::regex("\\(([0-9]+) samples\\)"))) << r.out;
	EXPECT_EQ(std::stoi(m[1].str()), held_out.samples) << r.out;
	ASSERT_TRUE(std::regex_search(r.out, m, std::regex("\n  hand +([0-9]+) +([0-9]+)\n")))
		<< r.out;
	EXPECT_EQ(std::stoi(m[1].str()), tp) << r.out;
	EXPECT_EQ(std::stoi(m[2].str()), fn) << r.out;
	ASSERT_TRUE(std::regex_search(r.out, m, std::regex("\n  not hand +([0-9]+) +([0-9]+)\n")))
		<< r.out;
	EXPECT_EQ(std::stoi(m[1].str()), fp) << r.out;
	EXPECT_EQ(std::stoi(m[2].str()), tn) << r.out;
}

TEST_F(DetectTools, ScoresAndTrainingAreReproducible)
{
	ASSERT_EQ(default_training().exit_code, 0) << describe_run(default_training());
	auto eval = [&](const fs::path &model, const std::string &tag) {
		const fs::path json_path = dir() / (tag + ".json");
		const ToolResult r = run({"detect-eval", "--model", model.string(), "--data",
					  small().string(), "--json", json_path.string()},
					 tag);
		EXPECT_EQ(r.exit_code, 0) << describe_run(r);
		return read_text(json_path);
	};
	const std::string first = eval(default_model(), "repeat-1");
	ASSERT_FALSE(first.empty());
	EXPECT_EQ(eval(default_model(), "repeat-2"), first) << "same model, same data";

	// The same training again, with the default seed spelled out.
	const fs::path again = dir() / "again.yml.gz";
	const ToolResult r = run({"train", "--data", small().string(), "--out", again.string(),
				  "--trees", std::to_string(kTrees), "--seed", "1"},
				 "train-again");
	ASSERT_EQ(r.exit_code, 0) << describe_run(r);
	EXPECT_EQ(eval(again, "repeat-3"), first) << "same seed, same data";
}

TEST_F(DetectTools, TrainsAnSvmOnLocalOlbpWithoutSkinFilter)
{
	const fs::path model_path = dir() / "svm.yml.gz";
	const ToolResult r = run({"train", "--data", small().string(), "--out", model_path.string(),
				  "--classifier", "svm", "--features", "local", "--lbp", "olbp",
				  "--skin-filter", "off"},
				 "train-svm");
	ASSERT_EQ(r.exit_code, 0) << describe_run(r);
	EXPECT_TRUE(trained_rows(r.out, "svm", "olbp-local-noskin", model_path.string())) << r.out;
	std::string error;
	const auto model = HandClassifier::load(model_path.string(), &error);
	ASSERT_NE(model, nullptr) << error;
	EXPECT_EQ(model->spec().kind, ClassifierKind::Svm);
	EXPECT_EQ(model->features().lbp, LbpVariant::Original);
	EXPECT_EQ(model->features().form, FeatureForm::Local);
	EXPECT_FALSE(model->features().skin_filter);
	EXPECT_GT(model->svm_c(), 0.0) << "the grid search chose no C";
}

TEST_F(DetectTools, BadOptionValuesNameThemselves)
{
	struct Bad {
		const char *option, *value;
	};
	const Bad bad[] = {{"--lbp", "xlbp"},
			   {"--classifier", "tree"},
			   {"--skin-filter", "maybe"},
			   {"--features", "hog"}};
	for (const Bad &b : bad) {
		const fs::path out = dir() / (std::string("bad-") + b.value + ".yml.gz");
		const ToolResult r = run({"train", "--data", small().string(), "--out",
					  out.string(), b.option, b.value},
					 std::string("bad-") + b.value);
		EXPECT_NE(r.exit_code, 0) << b.option << " " << b.value << "\n" << describe_run(r);
		EXPECT_NE(r.err.find(b.value), std::string::npos)
			<< b.option << " " << b.value << "\n"
			<< describe_run(r);
		EXPECT_FALSE(fs::exists(out)) << "a model was written for " << b.value;
	}
}

TEST_F(DetectTools, MissingFilesNameThemselves)
{
	const std::string model = "/nonexistent.yml";
	ASSERT_FALSE(fs::exists(model));
	const ToolResult eval =
		run({"detect-eval", "--model", model, "--data", small().string()}, "missing-model");
	EXPECT_NE(eval.exit_code, 0) << describe_run(eval);
	EXPECT_NE(eval.err.find(model), std::string::npos) << describe_run(eval);

	const std::string data = "/nonexistent";
	ASSERT_FALSE(fs::exists(data));
	const fs::path out = dir() / "missing-data.yml.gz";
	const ToolResult train =
		run({"train", "--data", data, "--out", out.string()}, "missing-data");
	EXPECT_NE(train.exit_code, 0) << describe_run(train);
	EXPECT_NE(train.err.find(data), std::string::npos) << describe_run(train);
	EXPECT_FALSE(fs::exists(out));
}

TEST_F(DetectTools, MirrorAndDegradedCopiesTripleTheRows)
{
	const fs::path model_path = dir() / "augmented.yml.gz";
	const ToolResult r = run({"train", "--data", small().string(), "--out", model_path.string(),
				  "--trees", std::to_string(kTrees), "--mirror", "--degraded", "1"},
				 "train-augmented");
	ASSERT_EQ(r.exit_code, 0) << describe_run(r);
	const std::optional<int> rows =
		trained_rows(r.out, "rf", "elbp-global-skin", model_path.string());
	ASSERT_TRUE(rows) << r.out;
	// Each training sample, its mirror image and one degraded copy.
	EXPECT_EQ(*rows, 3 * count_split(set_, false).samples);
	std::string error;
	EXPECT_NE(HandClassifier::load(model_path.string(), &error), nullptr) << error;
}

} // namespace
