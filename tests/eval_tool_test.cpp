// The `handtrack eval` command line as a user runs it: the built binary on one real annotated
// clip, its JSON and report checked against the clip list and labels read here independently,
// and its refusals of bad options.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace
{

constexpr const char *kCascade =
	"/usr/share/opencv4/haarcascades/haarcascade_frontalface_default.xml";
constexpr const char *kClip = "ppl_sgb_example";

// The directory that holds eval/: $HANDTRACK_DATA, else the shared data beside the source tree.
fs::path data_dir()
{
	if (const char *env = std::getenv("HANDTRACK_DATA"))
		return env;
	return fs::path(HANDTRACK_SOURCE_DIR) / "../shared/data";
}

// A fresh directory per test, removed afterwards, so runs never see each other's outputs.
class TempDir
{
public:
	TempDir()
	{
		std::string pattern =
			(fs::temp_directory_path() / "handtrack_eval_XXXXXX").string();
		if (mkdtemp(pattern.data()) != nullptr)
			path_ = pattern;
	}
	~TempDir()
	{
		std::error_code ignored;
		if (!path_.empty())
			fs::remove_all(path_, ignored);
	}
	TempDir(const TempDir &) = delete;
	TempDir &operator=(const TempDir &) = delete;
	const fs::path &path() const { return path_; }

private:
	fs::path path_;
};

// Single quotes pass everything through the shell literally but a single quote itself.
std::string quoted(const std::string &s)
{
	std::string out = "'";
	for (const char c : s)
		out += c == '\'' ? std::string("'\\''") : std::string(1, c);
	return out + "'";
}

std::string read_text(const fs::path &path)
{
	std::ifstream in(path);
	std::ostringstream s;
	s << in.rdbuf();
	return s.str();
}

struct ToolResult {
	int exit_code = -1; // -1: did not exit normally (killed by a signal, or no shell)
	std::string out, err;
};

// Runs the built tool with these arguments, stdout and stderr each to a file in dir.
ToolResult run_tool(const std::vector<std::string> &args, const fs::path &dir)
{
	const fs::path out = dir / "stdout.txt", err = dir / "stderr.txt";
	std::string command = quoted(HANDTRACK_TOOL);
	for (const std::string &a : args)
		command.append(" ").append(quoted(a));
	command.append(" >").append(quoted(out.string()));
	command.append(" 2>").append(quoted(err.string()));
	const int status = std::system(command.c_str());
	ToolResult r;
	if (status != -1 && WIFEXITED(status))
		r.exit_code = WEXITSTATUS(status);
	r.out = read_text(out);
	r.err = read_text(err);
	return r;
}

// One CSV record (RFC 4180: quoted fields may hold commas, "" is a quote). The data files hold
// no line breaks inside quotes, so a record is a line.
std::vector<std::string> csv_fields(const std::string &line)
{
	std::vector<std::string> fields(1);
	bool in_quotes = false;
	for (size_t i = 0; i < line.size(); ++i) {
		const char c = line[i];
		if (in_quotes) {
			if (c == '"' && i + 1 < line.size() && line[i + 1] == '"')
				fields.back() += line[++i];
			else if (c == '"')
				in_quotes = false;
			else
				fields.back() += c;
		} else if (c == '"') {
			in_quotes = true;
		} else if (c == ',') {
			fields.emplace_back();
		} else if (c != '\r') {
			fields.back() += c;
		}
	}
	return fields;
}

// Every record of a CSV file as column name -> value.
std::vector<std::map<std::string, std::string>> read_csv(const fs::path &path)
{
	std::vector<std::map<std::string, std::string>> rows;
	std::ifstream in(path);
	std::string line;
	if (!std::getline(in, line))
		return rows;
	const std::vector<std::string> header = csv_fields(line);
	while (std::getline(in, line)) {
		if (line.empty() || line == "\r")
			continue;
		const std::vector<std::string> fields = csv_fields(line);
		std::map<std::string, std::string> row;
		for (size_t i = 0; i < header.size() && i < fields.size(); ++i)
			row[header[i]] = fields[i];
		rows.push_back(std::move(row));
	}
	return rows;
}

// A clip list that parses but names no clip: the error tests below run against it, so that
// the one bad option is the only thing wrong (EvalTool.AcceptsAnEmptyClipList shows it is).
fs::path empty_clip_dir(const fs::path &dir)
{
	const fs::path clips = dir / "clips";
	fs::create_directories(clips / "labels");
	std::ofstream(clips / "clips.csv") << "name,file,shoulder_px\n";
	return clips;
}

TEST(EvalTool, RealClipScoresAsLabelled)
{
	const fs::path eval = data_dir() / "eval";
	if (!fs::is_directory(eval))
		GTEST_SKIP() << "real data not found at " << eval << "; set HANDTRACK_DATA";
	if (!fs::exists(kCascade))
		GTEST_SKIP() << "OpenCV's frontal face cascade is not installed at " << kCascade;
	ASSERT_TRUE(fs::exists(HANDTRACK_TOOL)) << HANDTRACK_TOOL;

	// What the tool should find, from the data files themselves.
	const auto clips = read_csv(eval / "clips.csv");
	const std::map<std::string, std::string> *entry = nullptr;
	for (const auto &row : clips)
		if (row.count("name") && row.at("name") == kClip)
			entry = &row;
	ASSERT_NE(entry, nullptr) << kClip << " is not in " << eval / "clips.csv";
	for (const char *column : {"frames", "labelled_right", "labelled_left"})
		ASSERT_TRUE(entry->count(column)) << "clips.csv has no column " << column;
	const int frames = std::stoi(entry->at("frames"));
	const int labelled_right = std::stoi(entry->at("labelled_right"));
	const int labelled_left = std::stoi(entry->at("labelled_left"));
	EXPECT_EQ(frames, 133) << "not the version of the clip this test was written against";

	const auto labels = read_csv(eval / "labels" / (std::string(kClip) + ".csv"));
	int visible_right = 0, visible_left = 0;
	for (const auto &row : labels) {
		visible_right += row.count("right_visible") && row.at("right_visible") == "1";
		visible_left += row.count("left_visible") && row.at("left_visible") == "1";
	}
	EXPECT_EQ(static_cast<int>(labels.size()), frames) << "label rows";
	EXPECT_EQ(visible_right, labelled_right) << "clips.csv disagrees with the labels file";
	EXPECT_EQ(visible_left, labelled_left) << "clips.csv disagrees with the labels file";

	const TempDir tmp;
	ASSERT_FALSE(tmp.path().empty()) << "cannot create a temporary directory";
	const fs::path json_path = tmp.path() / "out.json", report = tmp.path() / "report";
	const ToolResult r = run_tool({"eval", "--mode", "T", "--preset", "default", "--clips",
				       eval.string(), "--clip", kClip, "--json", json_path.string(),
				       "--report", report.string()},
				      tmp.path());
	ASSERT_EQ(r.exit_code, 0) << "stderr:\n" << r.err << "stdout:\n" << r.out;

	nlohmann::json j;
	ASSERT_NO_THROW(j = nlohmann::json::parse(read_text(json_path))) << json_path;
	ASSERT_TRUE(j.contains("clips") && j["clips"].is_array()) << j.dump(2);
	ASSERT_EQ(j["clips"].size(), 1u) << j.dump(2);
	const nlohmann::json &clip = j["clips"][0];
	EXPECT_EQ(clip.at("name"), kClip);
	EXPECT_EQ(clip.at("frames"), frames);
	EXPECT_EQ(clip.at("right").at("evaluated"), labelled_right);
	EXPECT_EQ(clip.at("left").at("evaluated"), labelled_left);
	const double right = clip.at("right").at("lambda");
	const double left = clip.at("left").at("lambda");
	EXPECT_NEAR(j.at("overall").at("mean_lambda").get<double>(), (right + left) / 2.0, 1e-12);
	// A regression floor, below what the default preset gives today, not a target.
	EXPECT_GE(right, 0.6) << "right-hand lambda on " << kClip;
	EXPECT_GE(left, 0.6) << "left-hand lambda on " << kClip;

	for (const std::string &file : std::vector<std::string>{
		     "report.md", "lambda.png", std::string(kClip) + "_trajectory.png"})
		EXPECT_TRUE(fs::is_regular_file(report / file)) << report / file;
}

TEST(EvalTool, DetectionModeWithANeutralDetectorScoresAsTracking)
{
	// DT whose detector neither gates, nor drops, nor weighs (boost 1) must track
	// exactly as T: the detection plumbing itself changes nothing. The default
	// DT, which does weigh, runs and says so.
	const fs::path eval = data_dir() / "eval";
	if (!fs::is_directory(eval))
		GTEST_SKIP() << "real data not found at " << eval << "; set HANDTRACK_DATA";
	const TempDir tmp;
	ASSERT_FALSE(tmp.path().empty()) << "cannot create a temporary directory";
	auto scores = [&](const std::vector<std::string> &extra, const std::string &name) {
		std::vector<std::string> args = {"eval",
						 "--clips",
						 eval.string(),
						 "--clip",
						 kClip,
						 "--json",
						 (tmp.path() / name).string()};
		args.insert(args.end(), extra.begin(), extra.end());
		const ToolResult r = run_tool(args, tmp.path());
		EXPECT_EQ(r.exit_code, 0) << r.err;
		nlohmann::json j;
		EXPECT_NO_THROW(j = nlohmann::json::parse(read_text(tmp.path() / name)));
		return j;
	};
	const nlohmann::json t = scores({"--mode", "T"}, "t.json");
	const nlohmann::json neutral =
		scores({"--mode", "DT", "--set", "detection.start_only_hands=false", "--set",
			"detection.verify_misses=0", "--set", "tracking.init_hand_boost=1"},
		       "neutral.json");
	EXPECT_EQ(neutral.at("mode"), "DT");
	EXPECT_EQ(neutral.at("clips"), t.at("clips"));
	const nlohmann::json dt = scores({"--mode", "DT"}, "dt.json");
	EXPECT_EQ(dt.at("mode"), "DT");
	ASSERT_EQ(dt.at("clips").size(), 1u);
	EXPECT_EQ(dt.at("clips")[0].at("right").at("evaluated"),
		  t.at("clips")[0].at("right").at("evaluated"));

	// DTL scores the same frames and says what learning cost.
	const nlohmann::json learnt = scores({"--mode", "DTL"}, "dtl.json");
	EXPECT_EQ(learnt.at("mode"), "DTL");
	ASSERT_EQ(learnt.at("clips").size(), 1u);
	EXPECT_EQ(learnt.at("clips")[0].at("right").at("evaluated"),
		  t.at("clips")[0].at("right").at("evaluated"));
	const ToolResult dtl = run_tool(
		{"eval", "--mode", "DTL", "--clips", eval.string(), "--clip", kClip}, tmp.path());
	ASSERT_EQ(dtl.exit_code, 0) << dtl.err;
	EXPECT_NE(dtl.out.find("learning: "), std::string::npos) << dtl.out;
	EXPECT_NE(dtl.out.find(" SIFT runs per frame, "), std::string::npos) << dtl.out;
}

TEST(EvalTool, AcceptsAnEmptyClipList)
{
	const TempDir tmp;
	ASSERT_FALSE(tmp.path().empty()) << "cannot create a temporary directory";
	const ToolResult r =
		run_tool({"eval", "--mode", "T", "--clips", empty_clip_dir(tmp.path()).string()},
			 tmp.path());
	EXPECT_EQ(r.exit_code, 0) << r.err;
}

TEST(EvalTool, RejectsUnknownMode)
{
	const TempDir tmp;
	ASSERT_FALSE(tmp.path().empty()) << "cannot create a temporary directory";
	const ToolResult r =
		run_tool({"eval", "--mode", "XX", "--clips", empty_clip_dir(tmp.path()).string()},
			 tmp.path());
	EXPECT_NE(r.exit_code, 0);
	EXPECT_NE(r.err.find("XX"), std::string::npos) << r.err;
	EXPECT_NE(r.err.find("mode"), std::string::npos) << r.err;
}

TEST(EvalTool, RejectsUnknownPreset)
{
	const TempDir tmp;
	ASSERT_FALSE(tmp.path().empty()) << "cannot create a temporary directory";
	const ToolResult r = run_tool({"eval", "--mode", "T", "--preset", "nope", "--clips",
				       empty_clip_dir(tmp.path()).string()},
				      tmp.path());
	EXPECT_NE(r.exit_code, 0);
	EXPECT_NE(r.err.find("nope"), std::string::npos) << r.err;
	EXPECT_NE(r.err.find("preset"), std::string::npos) << r.err;
}

TEST(EvalTool, RejectsMissingClipList)
{
	const TempDir tmp;
	ASSERT_FALSE(tmp.path().empty()) << "cannot create a temporary directory";
	const ToolResult r =
		run_tool({"eval", "--mode", "T", "--clips", "/nonexistent"}, tmp.path());
	EXPECT_NE(r.exit_code, 0);
	EXPECT_NE(r.err.find("clips.csv"), std::string::npos) << r.err;
}

TEST(EvalTool, RejectsOutOfRangeParameter)
{
	const TempDir tmp;
	ASSERT_FALSE(tmp.path().empty()) << "cannot create a temporary directory";
	const ToolResult r = run_tool({"eval", "--mode", "T", "--set", "skin.threshold=999",
				       "--clips", empty_clip_dir(tmp.path()).string()},
				      tmp.path());
	EXPECT_NE(r.exit_code, 0);
	EXPECT_NE(r.err.find("skin.threshold"), std::string::npos) << r.err;
	EXPECT_NE(r.err.find("999"), std::string::npos) << r.err;
	// Saying only that the value is wrong would leave the user guessing what is allowed.
	EXPECT_NE(r.err.find("[0, 254]"), std::string::npos) << r.err;
}

// `handtrack bench` on the first frames of the real clips: both pipelines run the same
// frames, the JSON carries the keys the issue names, and the figures add up.
TEST(BenchTool, ComparesOursWithTheReferenceOnTheSameFrames)
{
	const fs::path eval = data_dir() / "eval";
	if (!fs::exists(eval / "clips.csv"))
		GTEST_SKIP() << "no real clips at " << eval << " (set HANDTRACK_DATA)";
	const TempDir tmp;
	ASSERT_FALSE(tmp.path().empty()) << "cannot create a temporary directory";
	const fs::path out = tmp.path() / "bench.json";
	const ToolResult r =
		run_tool({"bench", "--mode", "T", "--size", "320x240", "--clips", eval.string(),
			  "--frames", "30", "--rounds", "2", "--json", out.string()},
			 tmp.path());
	ASSERT_EQ(r.exit_code, 0) << r.err;
	const nlohmann::json j = nlohmann::json::parse(read_text(out));
	for (const char *p : {"ours", "reference"}) {
		EXPECT_GT(j[p]["fps"].get<double>(), 0.0) << p;
		EXPECT_GE(j[p]["p99_ms"].get<double>(), j[p]["p50_ms"].get<double>()) << p;
		double stages = 0.0;
		for (const auto &[name, ms] : j[p]["stage_ms"].items())
			stages += ms.get<double>();
		// The stages are the whole frame, measured apart: they cannot exceed it.
		EXPECT_LE(stages, j[p]["mean_ms"].get<double>() * 1.05) << p;
	}
	// 30 frames of the first clip (62 frames long), twice each.
	EXPECT_EQ(j["frames"], 30);
	EXPECT_EQ(j["rounds"], 2);
	EXPECT_EQ(j["tracks"]["frames"], 30);
	EXPECT_NEAR(j["ratio"].get<double>(),
		    j["ours"]["fps"].get<double>() / j["reference"]["fps"].get<double>(), 1e-9);
	EXPECT_NE(r.out.find("ratio (reference time / ours)"), std::string::npos) << r.out;
}

TEST(BenchTool, RejectsABadSizeAndAnUnknownProfile)
{
	const TempDir tmp;
	ASSERT_FALSE(tmp.path().empty()) << "cannot create a temporary directory";
	ToolResult r =
		run_tool({"bench", "--size", "640by480", "--clips", "/nonexistent"}, tmp.path());
	EXPECT_NE(r.exit_code, 0);
	EXPECT_NE(r.err.find("--size: '640by480'"), std::string::npos) << r.err;
	r = run_tool({"bench", "--profile", "phone-huge", "--clips", "/nonexistent"}, tmp.path());
	EXPECT_NE(r.exit_code, 0);
	EXPECT_NE(r.err.find("unknown profile 'phone-huge'"), std::string::npos) << r.err;
	EXPECT_NE(r.err.find("phone-mid"), std::string::npos) << r.err;
}

} // namespace
