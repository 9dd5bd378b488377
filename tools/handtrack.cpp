// handtrack: the tools beside the daemon.
//   handtrack run  --source URI [--preset P]      print hand positions per frame
//   handtrack eval --mode T --clips DIR [...]      score tracking on annotated clips
//   handtrack watch [--socket P] [--count N]       print the daemon's reports
//   handtrack train / detect-eval / detect-compare the hand detector (detect_commands.cpp)
//   handtrack bench --mode DTL --size 640x480      ours against the reference (bench_command.cpp)
#include "handtrack/clip_runner.hpp"
#include "handtrack/config.hpp"
#include "handtrack/evaluation.hpp"
#include "handtrack/report.hpp"
#include "handtrack/synthetic_scene.hpp"

#include "bench_command.hpp"
#include "detect_commands.hpp"
#include "terminal.hpp"
#include "unix_socket.hpp"

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <vector>

using namespace handtrack;
namespace fs = std::filesystem;

namespace
{

constexpr int kWatchProtoMajor = 1; // the protocol major this client understands

int fail(const std::string &message)
{
	std::fprintf(stderr, "handtrack: %s\n", message.c_str());
	return 1;
}

std::vector<std::string> g_sets;

// What learning cost, counted over runs: one line for run and eval.
struct LearningSummary {
	TrackerStats cost;
	std::int64_t voted = 0, reacquired = 0;

	void add(const ClipRun &run)
	{
		cost.frames += run.stats.frames;
		cost.seconds += run.stats.seconds;
		cost.learning_seconds += run.stats.learning_seconds;
		cost.sift_runs += run.stats.sift_runs;
		for (const FrameResult &r : run.results)
			for (const HandEstimate &h : r.hands) {
				voted += h.event == HandEvent::Voted;
				reacquired += h.event == HandEvent::Reacquired;
			}
	}
	void print(std::FILE *to) const
	{
		if (cost.frames == 0)
			return;
		std::fprintf(to,
			     "learning: %.2f SIFT runs per frame, %.2f ms per frame (%.1f %% of "
			     "tracking), %lld hand-frames chosen by vote, %lld re-acquired\n",
			     double(cost.sift_runs) / cost.frames,
			     1e3 * cost.learning_seconds / cost.frames,
			     cost.seconds > 0 ? 100.0 * cost.learning_seconds / cost.seconds : 0.0,
			     (long long)voted, (long long)reacquired);
	}
};

int run_command(const std::string &uri, const std::string &preset, const std::string &mode_text,
		const std::string &debug_dir, bool quiet)
{
	Config config;
	std::string error;
	Mode mode = Mode::T;
	if (!parse_mode(mode_text, mode, &error))
		return fail("--mode: " + error);
	if (!Config::from_preset_and_overrides(preset, g_sets, config, &error))
		return fail(error);
	config.mode = mode;
	ClipRun run;
	using Clock = std::chrono::steady_clock;
	Clock::time_point first_done, last_done;
	if (!quiet)
		std::printf("# source %s, preset %s; frame right(x,y,state) left(x,y,state)\n",
			    uri.c_str(), preset.c_str());
	const bool ok = run_source(
		config, uri, run, &error,
		[&](long i, long) {
			last_done = Clock::now();
			if (i == 1)
				first_done = last_done;
			if (quiet)
				return;
			const FrameResult &r =
				run.results.empty() ? FrameResult{} : run.results.back();
			(void)i;
			std::printf("%lld", static_cast<long long>(r.frame));
			for (Side s : kSides) {
				const HandEstimate &h = r.hand(s);
				if (h.has_position)
					std::printf("  %s %.1f %.1f %s%s%s", side_name(s),
						    h.ellipse.cx, h.ellipse.cy, state_name(h.state),
						    h.event == HandEvent::None ? "" : " ",
						    h.event == HandEvent::None
							    ? ""
							    : event_name(h.event));
				else
					std::printf("  %s - - %s", side_name(s),
						    state_name(h.state));
			}
			if (!run.truth.empty()) {
				const SceneTruth &t = run.truth.back();
				std::printf("  | truth");
				for (const HandTruth *h : {&t.right, &t.left})
					if (h->visible)
						std::printf(" %.1f %.1f", h->centre.x, h->centre.y);
					else
						std::printf(" - -");
			}
			std::printf("\n");
			std::fflush(stdout);
		},
		debug_dir);
	if (!ok)
		return fail(error);
	// Decoding and tracking one after the other on this thread: the baseline the daemon's
	// pipelined threads are measured against (scripts/daemon-throughput). Counted like the
	// daemon's figure: frames after the first over the time from the first one's end to the
	// last one's, so that start-up (the cascade, the decoder) is in neither.
	const std::size_t n = run.results.size();
	const double seconds = std::chrono::duration<double>(last_done - first_done).count();
	std::fprintf(stderr, "handtrack run: %zu frames, %.1f fps on one thread\n", n,
		     n > 1 && seconds > 0 ? double(n - 1) / seconds : 0.0);
	if (mode == Mode::DTL) {
		LearningSummary learning;
		learning.add(run);
		learning.print(stderr);
	}
	return 0;
}

// Per frame: each hand's state, estimate, label and error; for finding out
// where a clip goes wrong.
void print_trace(const std::string &name, double radius, const ClipRun &run,
		 const std::vector<LabelRow> &labels)
{
	for (size_t f = 0; f < run.results.size() && f < labels.size(); ++f) {
		std::printf("%s %3zu face=%c", name.c_str(), f,
			    run.results[f].face_detected_this_frame
				    ? 'D'
				    : (run.results[f].face ? 'h' : '-'));
		for (Side s : kSides) {
			const auto &e = run.positions[f][index(s)];
			const auto &l = labels[f].hand[index(s)];
			const HandEstimate &h = run.results[f].hand(s);
			std::printf(" | %c %-8s%c", side_name(s)[0], state_name(h.state),
				    h.event == HandEvent::Voted        ? 'V'
				    : h.event == HandEvent::Reacquired ? 'R'
								       : ' ');
			if (e)
				std::printf(" est %6.1f %6.1f", e->x, e->y);
			else
				std::printf(" est      -      -");
			if (l)
				std::printf(" lab %6.1f %6.1f", l->x, l->y);
			else
				std::printf(" lab      -      -");
			if (e && l) {
				const double d = std::hypot(e->x - l->x, e->y - l->y);
				std::printf(" d %5.1f%s", d, d <= radius ? " ok" : "   ");
			}
		}
		std::printf("\n");
	}
}

// Scores every synthetic scene against its exact truth: lambda within
// radius px, the worst error while a hand is visible, identity swaps.
int scenes_eval_command(const std::string &preset, double radius, const std::string &json_path)
{
	Config config;
	std::string error;
	if (!Config::from_preset_and_overrides(preset, g_sets, config, &error))
		return fail(error);
	std::printf("synthetic scenes, preset %s, radius %.1f px\n", preset.c_str(), radius);
	std::printf("%-14s %6s %14s %14s %9s %9s %6s\n", "scene", "frames", "right", "left",
		    "max_r_px", "max_l_px", "swaps");
	nlohmann::json j = nlohmann::json::array();
	Progress progress(stderr_is_terminal());
	for (const SceneInfo &scene : SyntheticScene::scenes()) {
		ClipRun run;
		if (!run_source(config, "synthetic:" + scene.name, run, &error,
				[&](long f, long total) {
					progress.update(scene.name + " frame " + std::to_string(f) +
							"/" + std::to_string(total));
				}))
			return fail(error);
		std::vector<LabelRow> labels(run.truth.size());
		for (size_t f = 0; f < run.truth.size(); ++f) {
			if (run.truth[f].right.visible)
				labels[f].hand[0] = run.truth[f].right.centre;
			if (run.truth[f].left.visible)
				labels[f].hand[1] = run.truth[f].left.centre;
		}
		const ClipScore s = score_clip(scene.name, radius, run.positions, labels);
		double worst[2] = {0, 0};
		for (size_t f = 0; f < labels.size(); ++f)
			for (int h = 0; h < 2; ++h)
				if (labels[f].hand[h]) {
					const auto &e = run.positions[f][h];
					const double d =
						e ? std::hypot(e->x - labels[f].hand[h]->x,
							       e->y - labels[f].hand[h]->y)
						  : std::numeric_limits<double>::infinity();
					worst[h] = std::max(worst[h], d);
				}
		progress.done();
		// A hand visible in some frame with no estimate there has no finite worst error.
		auto px = [](double v) {
			char b[16];
			std::snprintf(b, sizeof b, std::isfinite(v) ? "%.1f" : "no est", v);
			return std::string(b);
		};
		auto px_json = [](double v) {
			return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json();
		};
		std::printf("%-14s %6d %8.3f (%3d) %8.3f (%3d) %9s %9s %6d\n", scene.name.c_str(),
			    s.frames, s.hands[0].lambda(), s.hands[0].evaluated,
			    s.hands[1].lambda(), s.hands[1].evaluated, px(worst[0]).c_str(),
			    px(worst[1]).c_str(), s.swaps);
		j.push_back(
			{{"name", scene.name},
			 {"frames", s.frames},
			 {"right",
			  {{"lambda", s.hands[0].lambda()}, {"max_error_px", px_json(worst[0])}}},
			 {"left",
			  {{"lambda", s.hands[1].lambda()}, {"max_error_px", px_json(worst[1])}}},
			 {"swaps", s.swaps}});
	}
	if (!json_path.empty()) {
		std::ofstream f(json_path);
		if (!(f << nlohmann::json{{"scenes", j}}.dump(2) << "\n"))
			return fail("cannot write --json file '" + json_path + "'");
	}
	return 0;
}

struct EvalOptions {
	std::string mode = "T";
	std::string preset = "default";
	std::string clips;
	std::string json;
	std::string report;
	std::string only;
	std::string debug_dir;
	bool trace = false;
};

int eval_command(const EvalOptions &o)
{
	Config config;
	std::string error;
	Mode mode = Mode::T;
	if (!parse_mode(o.mode, mode, &error))
		return fail("--mode: " + error);
	if (!Config::from_preset_and_overrides(o.preset, g_sets, config, &error))
		return fail(error);
	config.mode = mode;
	std::vector<ClipEntry> clips;
	if (!read_clip_list((fs::path(o.clips) / "clips.csv").string(), clips, &error))
		return fail(error);

	std::vector<ClipScore> scores;
	LearningSummary learning;
	Progress progress(stderr_is_terminal());
	for (size_t i = 0; i < clips.size(); ++i) {
		const ClipEntry &c = clips[i];
		if (!o.only.empty() && c.name != o.only)
			continue;
		std::vector<LabelRow> labels;
		if (!read_labels((fs::path(o.clips) / "labels" / (c.name + ".csv")).string(),
				 labels, &error))
			return fail(error);
		ClipRun run;
		const std::string uri = "file:" + (fs::path(o.clips) / c.file).string();
		const std::string dbg = o.debug_dir.empty() ? "" : o.debug_dir + "/" + c.name;
		if (!run_source(
			    config, uri, run, &error,
			    [&](long f, long total) {
				    progress.update("[" + std::to_string(i + 1) + "/" +
						    std::to_string(clips.size()) + "] " + c.name +
						    " frame " + std::to_string(f) + "/" +
						    std::to_string(total));
			    },
			    dbg))
			return fail(error);
		if (run.positions.size() != labels.size())
			std::fprintf(stderr,
				     "handtrack: warning: %s decoded %zu frames, labels have %zu\n",
				     c.name.c_str(), run.positions.size(), labels.size());
		scores.push_back(score_clip(c.name, c.shoulder_px / 10.0, run.positions, labels));
		learning.add(run);
		if (o.trace)
			print_trace(c.name, c.shoulder_px / 10.0, run, labels);
	}
	progress.done();
	const OverallScore overall = score_overall(scores);

	std::printf("mode %s, preset %s, clips %s\n", o.mode.c_str(), o.preset.c_str(),
		    o.clips.c_str());
	std::printf("%-28s %6s %7s %14s %14s %6s\n", "clip", "frames", "radius", "right", "left",
		    "swaps");
	for (const ClipScore &s : scores) {
		char hand[2][32];
		for (int h = 0; h < 2; ++h) {
			if (s.hands[h].evaluated)
				std::snprintf(hand[h], sizeof hand[h], "%.3f (%d)",
					      s.hands[h].lambda(), s.hands[h].evaluated);
			else
				std::snprintf(hand[h], sizeof hand[h], "-");
		}
		std::printf("%-28s %6d %7.1f %14s %14s %6d\n", s.name.c_str(), s.frames, s.radius,
			    hand[0], hand[1], s.swaps);
	}
	std::printf("overall: mean_lambda %.3f over %d hands, success_rate %.3f, swaps %d\n",
		    overall.mean_lambda, overall.evaluated_hands, overall.success_rate,
		    overall.swaps);
	if (mode == Mode::DTL)
		learning.print(stdout);

	if (!o.json.empty()) {
		nlohmann::json j;
		j["mode"] = o.mode;
		j["preset"] = o.preset;
		j["clips"] = nlohmann::json::array();
		for (const ClipScore &s : scores) {
			nlohmann::json c;
			c["name"] = s.name;
			c["frames"] = s.frames;
			for (Side side : kSides) {
				const HandScore &h = s.hands[index(side)];
				c[side_name(side)] = {{"lambda", h.lambda()},
						      {"evaluated", h.evaluated}};
			}
			c["swaps"] = s.swaps;
			j["clips"].push_back(c);
		}
		j["overall"] = {{"mean_lambda", overall.mean_lambda},
				{"success_rate", overall.success_rate},
				{"swaps", overall.swaps}};
		std::ofstream f(o.json);
		if (!(f << j.dump(2) << "\n"))
			return fail("cannot write --json file '" + o.json + "'");
	}
	if (!o.report.empty()) {
		ReportMeta meta{o.mode, o.preset, o.clips};
		if (!write_report(o.report, meta, scores, overall, &error))
			return fail(error);
	}
	return 0;
}

// One readable row per HANDS report.
std::string hands_row(const nlohmann::json &m)
{
	char buffer[160];
	std::string row;
	std::snprintf(buffer, sizeof buffer, "frame %6lld", m.value("frame", 0LL));
	row += buffer;
	for (const char *side : {"right", "left"}) {
		const nlohmann::json &h = m[side];
		const std::string state = h.value("state", "?");
		if (h.contains("x")) {
			std::snprintf(buffer, sizeof buffer, "  %c %-8s (%6.1f, %6.1f) %.2f",
				      side[0] == 'r' ? 'R' : 'L', state.c_str(),
				      h["x"].get<double>(), h["y"].get<double>(),
				      h.value("confidence", 0.0));
		} else {
			std::snprintf(buffer, sizeof buffer, "  %c %-8s %22s",
				      side[0] == 'r' ? 'R' : 'L', state.c_str(), "");
		}
		row += buffer;
	}
	if (m.contains("face")) {
		const nlohmann::json &f = m["face"];
		std::snprintf(buffer, sizeof buffer, "  face %d,%d %dx%d", f["x"].get<int>(),
			      f["y"].get<int>(), f["w"].get<int>(), f["h"].get<int>());
		row += buffer;
	} else {
		row += "  no face";
	}
	const double latency_ms =
		double(m.value("t_publish_ns", 0LL) - m.value("t_capture_ns", 0LL)) / 1e6;
	std::snprintf(buffer, sizeof buffer, "  %.1f ms", latency_ms);
	return row + buffer;
}

double percentile(std::vector<double> v, double q)
{
	if (v.empty())
		return 0.0;
	std::sort(v.begin(), v.end());
	const auto i = static_cast<std::size_t>(std::ceil(q * double(v.size()))) - 1;
	return v[std::min(i, v.size() - 1)];
}

struct WatchOptions {
	std::string socket;
	long count = -1;
	bool json = false;
	bool stats = false;
};

int watch_command(const WatchOptions &o)
{
	std::string error;
	const std::string path = o.socket.empty() ? default_socket_path(&error) : o.socket;
	if (path.empty())
		return fail(error);
	UniqueFd fd = connect_unix(path, &error);
	if (!fd)
		return fail(error);
	LineReader reader(fd.get());
	std::string line;
	const auto hello = reader.next(line, std::chrono::seconds(5));
	if (hello != LineReader::Status::Line)
		return fail("no VERSION message from " + path);
	const auto version = nlohmann::json::parse(line, nullptr, false);
	if (version.is_discarded() || version.value("class", "") != "VERSION")
		return fail("expected a VERSION message first, got: " + line.substr(0, 200));
	if (version.value("proto_major", 0) != kWatchProtoMajor)
		return fail("daemon speaks protocol " +
			    std::to_string(version.value("proto_major", 0)) + ", this client " +
			    std::to_string(kWatchProtoMajor));
	if (!send_all(fd.get(), "?WATCH={\"enable\":true}\n"))
		return fail("cannot send ?WATCH to " + path);

	long reports = 0;
	long gaps = 0;
	long long last_seq = -1, dropped = 0;
	std::vector<double> latencies;
	bool closed = false;
	while (o.count < 0 || reports < o.count) {
		const auto status = reader.next(line, std::chrono::hours(24));
		if (status == LineReader::Status::Timeout)
			continue;
		if (status != LineReader::Status::Line) {
			closed = true;
			break;
		}
		const auto m = nlohmann::json::parse(line, nullptr, false);
		if (m.is_discarded()) {
			std::fprintf(stderr, "handtrack watch: not JSON: %s\n",
				     line.substr(0, 200).c_str());
			continue;
		}
		const std::string cls = m.value("class", "");
		if (cls == "ERROR") {
			std::fprintf(stderr, "handtrack watch: daemon: %s\n",
				     m.value("message", "").c_str());
			continue;
		}
		if (cls != "HANDS")
			continue; // a later minor version may add classes
		++reports;
		const long long seq = m.value("seq", -1LL);
		if (last_seq >= 0 && seq != last_seq + 1)
			++gaps;
		last_seq = seq;
		dropped = m.value("dropped", 0LL);
		latencies.push_back(
			double(m.value("t_publish_ns", 0LL) - m.value("t_capture_ns", 0LL)) / 1e6);
		if (o.json)
			std::printf("%s\n", line.c_str());
		else
			std::printf("%s\n", hands_row(m).c_str());
		std::fflush(stdout);
	}
	if (closed)
		std::fprintf(stderr,
			     "handtrack watch: the daemon closed the connection after %ld "
			     "reports\n",
			     reports);
	if (o.stats)
		std::fprintf(stderr,
			     "handtrack watch: %ld reports, %ld seq gaps, %lld frames dropped by "
			     "the daemon, capture-to-publish latency p50 %.2f ms, p99 %.2f ms, max "
			     "%.2f ms\n",
			     reports, gaps, dropped, percentile(latencies, 0.5),
			     percentile(latencies, 0.99), percentile(latencies, 1.0));
	return closed && o.count >= 0 ? 1 : 0;
}

} // namespace

int main(int argc, char **argv)
{
	CLI::App app{"handtrack: tools for the two-hand tracker (run a source, evaluate on clips)"};
	app.require_subcommand(1);

	std::string run_uri = "synthetic", run_preset = "default", run_mode = "T", run_debug;
	auto *run = app.add_subcommand("run", "Track a source and print both hands per frame");
	run->add_option("--source", run_uri, "file:PATH or synthetic[:SCENE]")
		->capture_default_str();
	run->add_option("--preset", run_preset, "thesis or default")->capture_default_str();
	run->add_option("--mode", run_mode, "Configuration: T, DT or DTL")->capture_default_str();
	run->add_option("--overlay", run_debug,
			"Write an overlay PNG per frame into this directory");
	bool run_quiet = false;
	run->add_flag("--quiet", run_quiet, "Print only the throughput at the end");

	EvalOptions eo;
	auto *eval =
		app.add_subcommand("eval", "Score tracking on annotated clips (ALGORITHM.md 4)");
	eval->add_option("--mode", eo.mode, "Configuration: T, DT or DTL")->capture_default_str();
	eval->add_option("--preset", eo.preset, "thesis or default")->capture_default_str();
	eval->add_option("--clips", eo.clips, "Directory with clips.csv and labels/")->required();
	eval->add_option("--json", eo.json, "Write the scores as JSON to this file");
	eval->add_option("--report", eo.report,
			 "Write a Markdown report with plots into this directory");
	eval->add_option("--clip", eo.only, "Evaluate only the clip of this name");
	eval->add_option("--overlay", eo.debug_dir,
			 "Write overlay PNGs per clip into this directory");
	eval->add_flag("--trace", eo.trace, "Print every frame's estimates, labels and errors");

	auto *scenes = app.add_subcommand(
		"scenes", "List the synthetic scenes, or score the tracker on them");
	bool scenes_score = false;
	std::string scenes_preset = "default", scenes_json;
	double scenes_radius = 10.0;
	scenes->add_flag("--score", scenes_score,
			 "Track every scene and score it against its exact truth");
	scenes->add_option("--preset", scenes_preset, "thesis or default")->capture_default_str();
	scenes->add_option("--radius", scenes_radius, "Correct within this many pixels")
		->capture_default_str();
	scenes->add_option("--json", scenes_json, "Write the scores as JSON to this file");
	std::string config_preset = "default";
	auto *config = app.add_subcommand("config", "Print every parameter of a preset");
	config->add_option("--preset", config_preset, "thesis or default")->capture_default_str();
	WatchOptions wo;
	auto *watch = app.add_subcommand(
		"watch", "Connect to handtrackd and print one line per report (like gpspipe)");
	watch->add_option("--socket", wo.socket,
			  "The daemon's socket (default $XDG_RUNTIME_DIR/handtrack.sock, or "
			  "/run/handtrack/handtrack.sock as root)");
	watch->add_option("--count", wo.count, "Stop after N reports")->check(CLI::PositiveNumber);
	watch->add_flag("--json", wo.json, "Print each report's raw JSON line");
	watch->add_flag("--stats", wo.stats,
			"At the end, print the report count, seq gaps and capture-to-publish "
			"latency p50/p99 on stderr");
	add_detect_commands(app);
	add_bench_command(app, g_sets);
	for (CLI::App *sub : {run, eval, config, scenes})
		sub->add_option("--set", g_sets, "Override a parameter: KEY=VALUE (repeatable)");

	CLI11_PARSE(app, argc, argv);
	if (const int code = run_detect_commands(); code >= 0)
		return code;
	if (const int code = run_bench_command(); code >= 0)
		return code;
	if (*run)
		return run_command(run_uri, run_preset, run_mode, run_debug, run_quiet);
	if (*eval)
		return eval_command(eo);
	if (*watch)
		return watch_command(wo);
	if (*config) {
		Config c;
		std::string error;
		if (!Config::from_preset_and_overrides(config_preset, g_sets, c, &error))
			return fail(error);
		std::printf("%s", c.describe().c_str());
		return 0;
	}
	if (*scenes && scenes_score)
		return scenes_eval_command(scenes_preset, scenes_radius, scenes_json);
	if (*scenes) {
		for (const SceneInfo &s : SyntheticScene::scenes())
			std::printf("%-14s %s\n", s.name.c_str(), s.description.c_str());
		return 0;
	}
	return 0;
}
