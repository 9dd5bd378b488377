#include "bench_command.hpp"

#include "handtrack/clip_runner.hpp"
#include "handtrack/config.hpp"
#include "handtrack/evaluation.hpp"
#include "handtrack/profile.hpp"
#include "handtrack/tracker.hpp"

#include "terminal.hpp"

#include <nlohmann/json.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

namespace handtrack
{
namespace
{

namespace fs = std::filesystem;

struct BenchOptions {
	std::string mode = "DTL";
	std::string size = "640x480";
	std::string clips;
	std::string preset = "default";
	std::string json;
	std::string profile;
	long frames = 0; // 0 = every frame of every clip
	int rounds = 3;
	const std::vector<std::string> *sets = nullptr;
};

BenchOptions g_options;
CLI::App *g_command = nullptr;

int fail(const std::string &message)
{
	std::fprintf(stderr, "handtrack bench: %s\n", message.c_str());
	return 1;
}

// One clip decoded and resized, with what is needed to score it.
struct Clip {
	ClipEntry entry;
	std::vector<cv::Mat> frames;
	std::vector<LabelRow> labels; // empty when the directory has none
};

bool load_clips(const BenchOptions &o, const cv::Size &size, std::vector<Clip> &out,
		std::string *error)
{
	std::vector<ClipEntry> entries;
	if (!read_clip_list((fs::path(o.clips) / "clips.csv").string(), entries, error))
		return false;
	Progress progress(stderr_is_terminal());
	long total = 0;
	for (const ClipEntry &e : entries) {
		if (o.frames > 0 && total >= o.frames)
			break;
		Clip c;
		c.entry = e;
		const fs::path labels = fs::path(o.clips) / "labels" / (e.name + ".csv");
		if (fs::exists(labels) && !read_labels(labels.string(), c.labels, error))
			return false;
		cv::VideoCapture cap((fs::path(o.clips) / e.file).string());
		if (!cap.isOpened()) {
			*error = "cannot open clip '" + (fs::path(o.clips) / e.file).string() + "'";
			return false;
		}
		cv::Mat frame;
		while (cap.read(frame) && (o.frames <= 0 || total < o.frames)) {
			cv::Mat resized;
			cv::resize(frame, resized, size, 0, 0, cv::INTER_AREA);
			c.frames.push_back(resized);
			++total;
			progress.update("decoding " + e.name + " frame " +
					std::to_string(c.frames.size()));
		}
		out.push_back(std::move(c));
	}
	progress.done();
	if (total == 0) {
		*error = "no frames decoded from " + o.clips;
		return false;
	}
	return true;
}

// What one pipeline did over every round.
struct PipelineRun {
	const char *name;
	Config config;
	std::vector<double> ms;                             // per frame, every round
	std::vector<std::vector<FramePositions>> positions; // per clip, last round
	double seconds = 0.0;
	TrackerStats stats; // summed over clips and rounds
};

double percentile(std::vector<double> v, double p)
{
	if (v.empty())
		return 0.0;
	std::sort(v.begin(), v.end());
	const size_t i = std::min(v.size() - 1, size_t(std::ceil(p * double(v.size())) - 1));
	return v[i];
}

double peak_rss_mb()
{
	rusage u{};
	getrusage(RUSAGE_SELF, &u);
	return double(u.ru_maxrss) / 1024.0; // kB on Linux
}

bool run_pipeline(PipelineRun &p, const std::vector<Clip> &clips, Progress &progress,
		  const std::string &what, std::string *error)
{
	p.positions.assign(clips.size(), {});
	for (size_t ci = 0; ci < clips.size(); ++ci) {
		// A fresh tracker per clip, as eval runs them: each clip is its own scene.
		std::unique_ptr<Tracker> t = Tracker::create(p.config, error);
		if (!t)
			return false;
		std::vector<FramePositions> &pos = p.positions[ci];
		for (size_t f = 0; f < clips[ci].frames.size(); ++f) {
			const auto t0 = std::chrono::steady_clock::now();
			const FrameResult r = t->process(clips[ci].frames[f]);
			const double s =
				std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
					.count();
			p.ms.push_back(1e3 * s);
			p.seconds += s;
			FramePositions fp;
			for (Side s : kSides)
				if (r.hand(s).has_position)
					fp[index(s)] = cv::Point2d(r.hand(s).ellipse.cx,
								   r.hand(s).ellipse.cy);
			pos.push_back(fp);
			if (f % 16 == 0)
				progress.update(what + " " + p.name + ": " + clips[ci].entry.name +
						" frame " + std::to_string(f));
		}
		const TrackerStats &s = t->stats();
		p.stats.frames += s.frames;
		p.stats.seconds += s.seconds;
		p.stats.learning_seconds += s.learning_seconds;
		p.stats.sift_runs += s.sift_runs;
		for (size_t k = 0; k < s.stage_seconds.size(); ++k)
			p.stats.stage_seconds[k] += s.stage_seconds[k];
		p.stats.face_full_searches += s.face_full_searches;
		p.stats.face_local_searches += s.face_local_searches;
	}
	return true;
}

// Mean lambda over the labelled clips, positions taken back to each clip's own pixels.
double mean_lambda(const PipelineRun &p, const std::vector<Clip> &clips, const cv::Size &size,
		   bool &scored)
{
	std::vector<ClipScore> scores;
	for (size_t ci = 0; ci < clips.size(); ++ci) {
		const Clip &c = clips[ci];
		if (c.labels.empty())
			continue;
		const double kx = double(c.entry.width) / size.width;
		const double ky = double(c.entry.height) / size.height;
		std::vector<FramePositions> est = p.positions[ci];
		for (FramePositions &fp : est)
			for (auto &h : fp)
				if (h)
					*h = cv::Point2d((h->x + 0.5) * kx - 0.5,
							 (h->y + 0.5) * ky - 0.5);
		std::vector<LabelRow> labels = c.labels;
		labels.resize(std::min(labels.size(), est.size()));
		scores.push_back(score_clip(c.entry.name, c.entry.shoulder_px / 10.0, est, labels));
	}
	scored = !scores.empty();
	return scored ? score_overall(scores).mean_lambda : 0.0;
}

// Frames where the two pipelines' hands differ: a state, or a position by more than 1 px.
long disagreements(const PipelineRun &a, const PipelineRun &b, double &max_px)
{
	long n = 0;
	max_px = 0.0;
	for (size_t ci = 0; ci < a.positions.size(); ++ci)
		for (size_t f = 0; f < a.positions[ci].size(); ++f) {
			bool differs = false;
			for (int h = 0; h < 2; ++h) {
				const auto &p = a.positions[ci][f][h], &q = b.positions[ci][f][h];
				if (p.has_value() != q.has_value()) {
					differs = true;
				} else if (p) {
					const double d = cv::norm(*p - *q);
					max_px = std::max(max_px, d);
					differs |= d > 1.0;
				}
			}
			n += differs;
		}
	return n;
}

int bench(const BenchOptions &o)
{
	std::string error;
	Profile profile;
	const bool with_profile = !o.profile.empty();
	std::string mode_text = o.mode, size_text = o.size;
	if (with_profile) {
		if (!find_profile(default_profiles_path(), o.profile, profile, &error))
			return fail("--profile: " + error);
		mode_text = mode_name(profile.mode);
		size_text = std::to_string(profile.size.width) + "x" +
			    std::to_string(profile.size.height);
		cv::setNumThreads(profile.threads);
	}
	cv::Size size;
	if (!parse_size(size_text, size))
		return fail("--size: '" + size_text + "' is not WxH with sides 16..8192");
	Mode mode;
	if (!parse_mode(mode_text, mode, &error))
		return fail("--mode: " + error);
	std::vector<std::string> sets = *o.sets;
	if (with_profile)
		sets.insert(sets.begin(), profile.sets.begin(), profile.sets.end());
	Config ours;
	if (!Config::from_preset_and_overrides(o.preset, sets, ours, &error))
		return fail(error);
	ours.mode = mode;
	ours.kernels = Kernels::Fast;
	Config reference = ours;
	reference.kernels = Kernels::Reference;

	std::vector<Clip> clips;
	if (!load_clips(o, size, clips, &error))
		return fail(error);
	long frames = 0;
	for (const Clip &c : clips)
		frames += long(c.frames.size());
	const double rss_loaded = peak_rss_mb();

	std::array<PipelineRun, 2> runs{PipelineRun{"ours", ours, {}, {}, 0.0, {}},
					PipelineRun{"reference", reference, {}, {}, 0.0, {}}};
	Progress progress(stderr_is_terminal());
	for (int round = 0; round < o.rounds; ++round) {
		// Alternate which goes first, so neither always runs on a warm cache.
		for (int k = 0; k < 2; ++k) {
			PipelineRun &p = runs[size_t((round + k) % 2)];
			if (!run_pipeline(p, clips, progress,
					  "round " + std::to_string(round + 1) + "/" +
						  std::to_string(o.rounds),
					  &error))
				return fail(error);
		}
	}
	progress.done();

	const double peak = peak_rss_mb();
	std::printf("bench: mode %s, %dx%d, %ld frames x %d rounds, preset %s, %d OpenCV "
		    "threads\n",
		    mode_name(mode), size.width, size.height, frames, o.rounds, o.preset.c_str(),
		    cv::getNumThreads());
	std::printf("%-10s %9s %9s %9s %9s\n", "pipeline", "fps", "mean ms", "p50 ms", "p99 ms");
	nlohmann::json j;
	for (const PipelineRun &p : runs) {
		const double fps = double(p.ms.size()) / p.seconds;
		std::printf("%-10s %9.1f %9.3f %9.3f %9.3f\n", p.name, fps,
			    1e3 * p.seconds / double(p.ms.size()), percentile(p.ms, 0.5),
			    percentile(p.ms, 0.99));
		j[p.name] = {{"fps", fps},
			     {"mean_ms", 1e3 * p.seconds / double(p.ms.size())},
			     {"p50_ms", percentile(p.ms, 0.5)},
			     {"p99_ms", percentile(p.ms, 0.99)}};
	}
	std::printf("ms per frame by stage:\n%-10s", "pipeline");
	for (int k = 0; k < int(Stage::Count); ++k)
		std::printf(" %10s", stage_name(Stage(k)));
	std::printf(" %10s %10s\n", "learning", "face full/local");
	for (PipelineRun &p : runs) {
		std::printf("%-10s", p.name);
		const double n = double(std::max<std::int64_t>(1, p.stats.frames));
		for (int k = 0; k < int(Stage::Count); ++k) {
			std::printf(" %10.3f", 1e3 * p.stats.stage_seconds[size_t(k)] / n);
			j[p.name]["stage_ms"][stage_name(Stage(k))] =
				1e3 * p.stats.stage_seconds[size_t(k)] / n;
		}
		std::printf(" %10.3f %ld/%ld\n", 1e3 * p.stats.learning_seconds / n,
			    p.stats.face_full_searches, p.stats.face_local_searches);
		j[p.name]["sift_runs_per_frame"] = double(p.stats.sift_runs) / n;
	}
	const double ratio = runs[1].seconds / runs[0].seconds;
	std::printf("ratio (reference time / ours): %.2fx\n", ratio);
	j["ratio"] = ratio;
	double max_px = 0.0;
	const long differ = disagreements(runs[0], runs[1], max_px);
	std::printf("tracks: %ld of %ld frames differ (a state, or > 1 px); largest position "
		    "difference %.1f px\n",
		    differ, frames, max_px);
	j["tracks"] = {{"frames", frames}, {"differ", differ}, {"max_px", max_px}};
	bool scored = false;
	const double l0 = mean_lambda(runs[0], clips, size, scored);
	const double l1 = mean_lambda(runs[1], clips, size, scored);
	if (scored) {
		std::printf("mean lambda: ours %.3f, reference %.3f (difference %.1f points)\n", l0,
			    l1, 100.0 * (l0 - l1));
		j["ours"]["lambda"] = l0;
		j["reference"]["lambda"] = l1;
	}
	std::printf("peak RSS: %.1f MB (%.1f MB after decoding the frames)\n", peak, rss_loaded);
	j["peak_rss_mb"] = peak;
	j["rss_after_decoding_mb"] = rss_loaded;
	j["mode"] = mode_name(mode);
	j["size"] = size_text;
	j["frames"] = frames;
	j["rounds"] = o.rounds;
	int code = 0;
	if (with_profile) {
		// The budget: one frame's worth of time at the target rate, at p99.
		const double budget_ms = 1e3 / profile.fps;
		const double p99 = percentile(runs[0].ms, 0.99);
		const bool pass = p99 <= budget_ms;
		std::printf("profile %s (%s): p99 %.2f ms against %.2f ms per frame at %.0f fps: "
			    "%s, margin %.1f %%\n",
			    profile.name.c_str(), profile.board.c_str(), p99, budget_ms,
			    profile.fps, pass ? "PASS" : "FAIL",
			    100.0 * (budget_ms - p99) / budget_ms);
		j["profile"] = {{"name", profile.name},
				{"budget_ms", budget_ms},
				{"pass", pass},
				{"margin", (budget_ms - p99) / budget_ms}};
		code = pass ? 0 : 3;
	}
	if (!o.json.empty()) {
		std::ofstream out(o.json);
		out << j.dump(2) << "\n";
		if (!out)
			return fail("cannot write '" + o.json + "'");
	}
	return code;
}

} // namespace

void add_bench_command(CLI::App &app, std::vector<std::string> &sets)
{
	BenchOptions &o = g_options;
	o.sets = &sets;
	CLI::App *b = app.add_subcommand(
		"bench", "Time our pipeline against the reference build of the same method, "
			 "alternating in one process (run it under taskset -c 0,1)");
	b->add_option("--mode", o.mode, "Configuration: T, DT or DTL")->capture_default_str();
	b->add_option("--size", o.size, "Resize every frame to WxH first")->capture_default_str();
	b->add_option("--clips", o.clips, "Directory with clips.csv (and labels/ to score)")
		->required();
	b->add_option("--frames", o.frames, "Use only the first N frames (0: all)")
		->check(CLI::NonNegativeNumber);
	b->add_option("--rounds", o.rounds, "Runs of each pipeline, alternating")
		->check(CLI::PositiveNumber)
		->capture_default_str();
	b->add_option("--preset", o.preset, "thesis or default")->capture_default_str();
	b->add_option("--json", o.json, "Write the figures as JSON to this file");
	b->add_option("--profile", o.profile,
		      "Take size, mode and threads from this profile (profiles/profiles.json) "
		      "and check its per-frame budget: PASS or FAIL, exit 3 on FAIL");
	b->add_option("--set", sets, "Override a parameter: KEY=VALUE (repeatable)");
	g_command = b;
}

int run_bench_command()
{
	if (!g_command || !*g_command)
		return -1;
	return bench(g_options);
}

} // namespace handtrack
