// handtrack_allocations: heap allocations per frame of the pipeline, after warm-up, in each
// mode, counted by bench/heap_counter. With the fast kernels no stage makes any, in T, DT or
// DTL (learning included: our Sift, exact search, and the detector's patch without OpenCV's
// allocating calls), which ctest's Allocations.FastStagesMakeNone holds them to; the
// reference kernels allocate inside OpenCV.
//   handtrack_allocations [--frames N] [--warmup N] [--size WxH] [--scene NAME | --clip FILE]
//                         [--threads N]
//                         [--modes T,DT,DTL] [--kernels fast,reference] [--require-zero STAGE,...]
//                         [--profile NAME]
// --clip: frames of a video file (resized to --size, decoded beforehand, looped) instead of
// a synthetic scene.
// --profile: the shipped profile's parameters (its --set list), size and threads, unless
// --size or --threads says otherwise.
// --require-zero: exit 1 unless each named stage of the fast kernels, and process() as a
// whole, made no allocation in any mode run.
#include "heap_counter.hpp"

#include "handtrack/profile.hpp"
#include "handtrack/synthetic_scene.hpp"
#include "handtrack/tracker.hpp"

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

namespace
{
std::vector<std::string> split_list(const std::string &text)
{
	std::vector<std::string> out;
	std::string item;
	for (char c : text + ",") {
		if (c == ',') {
			if (!item.empty())
				out.push_back(item);
			item.clear();
		} else {
			item += c;
		}
	}
	return out;
}
long long allocations()
{
	return handtrack_heap_counts()->allocations.load();
}
long long allocated_bytes()
{
	return handtrack_heap_counts()->bytes.load();
}
} // namespace

using namespace handtrack;

int main(int argc, char **argv)
{
	long frames = 1000, warmup = 100;
	std::string size_text = "640x480", scene_name = "crossing";
	int threads = -1;
	std::string modes_text = "T,DT,DTL", kernels_text = "fast,reference", require_text;
	std::string profile_name, clip_path;
	bool size_given = false;
	for (int i = 1; i + 1 < argc; i += 2) {
		const std::string k = argv[i], v = argv[i + 1];
		if (k == "--frames")
			frames = std::atol(v.c_str());
		else if (k == "--warmup")
			warmup = std::atol(v.c_str());
		else if (k == "--size")
			size_text = v, size_given = true;
		else if (k == "--profile")
			profile_name = v;
		else if (k == "--scene")
			scene_name = v;
		else if (k == "--clip")
			clip_path = v;
		else if (k == "--threads")
			threads = std::atoi(v.c_str());
		else if (k == "--modes")
			modes_text = v;
		else if (k == "--kernels")
			kernels_text = v;
		else if (k == "--require-zero")
			require_text = v;
		else {
			std::fprintf(stderr, "handtrack_allocations: unknown option %s\n",
				     k.c_str());
			return 2;
		}
	}
	Profile profile;
	if (!profile_name.empty()) {
		std::string error;
		if (!find_profile(default_profiles_path(), profile_name, profile, &error)) {
			std::fprintf(stderr, "handtrack_allocations: --profile: %s\n",
				     error.c_str());
			return 2;
		}
		if (!size_given)
			size_text = std::to_string(profile.size.width) + "x" +
				    std::to_string(profile.size.height);
		if (threads < 0)
			threads = profile.threads;
	}
	cv::Size size;
	if (!parse_size(size_text, size) || frames <= 0 || warmup < 0) {
		std::fprintf(stderr, "handtrack_allocations: bad --size, --frames or --warmup\n");
		return 2;
	}
	if (threads >= 0)
		cv::setNumThreads(threads);
	std::vector<Mode> modes;
	for (const std::string &m : split_list(modes_text)) {
		Mode mode;
		if (!parse_mode(m, mode, nullptr)) {
			std::fprintf(stderr, "handtrack_allocations: --modes: unknown mode %s\n",
				     m.c_str());
			return 2;
		}
		modes.push_back(mode);
	}
	std::vector<Kernels> kernel_list;
	for (const std::string &k : split_list(kernels_text)) {
		if (k != "fast" && k != "reference") {
			std::fprintf(stderr,
				     "handtrack_allocations: --kernels: unknown kernels %s\n",
				     k.c_str());
			return 2;
		}
		kernel_list.push_back(k == "fast" ? Kernels::Fast : Kernels::Reference);
	}
	std::vector<int> required;
	for (const std::string &name : split_list(require_text)) {
		int found = -1;
		for (int st = 0; st < int(Stage::Count); ++st)
			if (name == stage_name(Stage(st)))
				found = st;
		if (found < 0) {
			std::fprintf(stderr,
				     "handtrack_allocations: --require-zero: unknown stage %s\n",
				     name.c_str());
			return 2;
		}
		required.push_back(found);
	}
	bool failed = false;
	const SyntheticScene scene(scene_name, size);
	// The clip decoded beforehand, up to 256 MB of frames, and the decoder closed: its
	// threads allocate while they run, and would count into whichever stage was running.
	std::vector<cv::Mat> clip;
	if (!clip_path.empty()) {
		cv::VideoCapture capture(clip_path);
		cv::Mat decoded;
		const size_t most = std::max<size_t>(1, (size_t(256) << 20) / (size.area() * 3));
		while (clip.size() < most && capture.read(decoded)) {
			clip.emplace_back();
			cv::resize(decoded, clip.back(), size, 0, 0, cv::INTER_AREA);
		}
		if (clip.empty()) {
			std::fprintf(stderr, "handtrack_allocations: --clip: no frames in %s\n",
				     clip_path.c_str());
			return 2;
		}
	}
	SceneTruth truth;
	// Frame f of the input: the scene's, or the clip's (from its start again at its end).
	auto next_frame = [&](long f, cv::Mat &bgr) {
		if (clip.empty())
			scene.render(int(f % scene.frame_count()), bgr, truth);
		else
			clip[size_t(f) % clip.size()].copyTo(bgr);
	};
	const std::string input = clip_path.empty() ? scene_name + " scene" : clip_path;
	std::printf("allocations per frame after %ld frames of warm-up, over %ld frames of the "
		    "%s at %dx%d, %d OpenCV threads%s%s\n",
		    warmup, frames, input.c_str(), size.width, size.height, cv::getNumThreads(),
		    profile_name.empty() ? "" : ", profile ", profile_name.c_str());
	set_allocation_probe(allocations);
	std::printf("%-5s %-10s %12s %12s", "mode", "kernels", "allocations", "bytes");
	for (int s = 0; s < int(Stage::Count); ++s)
		std::printf(" %10s", stage_name(Stage(s)));
	std::printf("\n");
	cv::Mat bgr;
	for (Mode mode : modes) {
		for (Kernels kernels : kernel_list) {
			Config c;
			std::string error;
			if (!Config::from_preset_and_overrides("default", profile.sets, c,
							       &error)) {
				std::fprintf(stderr, "handtrack_allocations: %s\n", error.c_str());
				return 2;
			}
			c.mode = mode;
			c.kernels = kernels;
			std::unique_ptr<Tracker> t = Tracker::create(c, &error);
			if (!t) {
				std::fprintf(stderr, "handtrack_allocations: %s\n", error.c_str());
				return 1;
			}
			long n = 0;
			long long made = 0, made_bytes = 0; // inside process(), after warm-up
			std::array<long long, std::size_t(Stage::Count)> start_stages{};
			for (long f = 0; f < warmup + frames; ++f) {
				next_frame(f, bgr);
				if (f == warmup)
					start_stages = t->stats().stage_allocations;
				// Counted around the call alone: rendering the scene allocates too.
				const long long a0 = allocations(), b0 = allocated_bytes();
				t->process(bgr);
				if (f >= warmup) {
					made += allocations() - a0;
					made_bytes += allocated_bytes() - b0;
					++n;
				}
			}
			const double per_frame = double(made) / double(n);
			const double bytes = double(made_bytes) / double(n);
			std::printf("%-5s %-10s %12.1f %12.0f", mode_name(mode),
				    kernels == Kernels::Fast ? "fast" : "reference", per_frame,
				    bytes);
			for (std::size_t s = 0; s < start_stages.size(); ++s)
				std::printf(" %10.1f", double(t->stats().stage_allocations[s] -
							      start_stages[s]) /
							       double(n));
			std::printf("\n");
			if (!required.empty() && kernels == Kernels::Fast && made != 0) {
				std::printf(
					"FAIL: %s, fast kernels: process() made %lld allocations "
					"in %ld frames\n",
					mode_name(mode), made, n);
				failed = true;
			}
			for (int st : required) {
				const long long in_stage =
					t->stats().stage_allocations[size_t(st)] -
					start_stages[size_t(st)];
				if (kernels == Kernels::Fast && in_stage != 0) {
					std::printf(
						"FAIL: %s, fast kernels: the %s stage made %lld "
						"allocations in %ld frames\n",
						mode_name(mode), stage_name(Stage(st)), in_stage,
						n);
					failed = true;
				}
			}
		}
	}
	if (!required.empty() && !failed)
		std::printf("PASS: no allocation in %s\n", require_text.c_str());
	return failed ? 1 : 0;
}
