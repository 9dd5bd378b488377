// The background stage's Gaussian mixture on real frames (ppl_sgb_example, its first 64
// frames in a row, resized to 320x240), after a warm-up of those frames so that the modes
// are those of a running tracker; the tracker's schedule, learning (OpenCV's automatic rate)
// on every other frame and only classifying (rate 0) on the others, one frame an iteration:
// - opencv: cv::BackgroundSubtractorMOG2::apply on OpenCV's threads; _1thread: with
//   cv::setNumThreads(1);
// - <isa>/1thread: GaussianMixtureBackground on that row kernel (Scalar: the scalar code),
//   no pool; <isa>/2threads: on a RowPool of 2, as in the tracker.
// Ratios in one run are what count (the machine is shared). Run pinned:
// taskset -c 0,1 handtrack_bench --benchmark_filter=mixture/
#include "bench_data.hpp"
#include "handtrack/gaussian_mixture.hpp"

#include <benchmark/benchmark.h>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/background_segm.hpp>
#include <opencv2/videoio.hpp>

#include <cstdlib>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace
{

using handtrack::Isa;

constexpr int kFrames = 64;

std::filesystem::path clip_path()
{
	return handtrack::bench::example_clip();
}

// Empty when the clip is absent.
const std::vector<cv::Mat> &frames()
{
	static const std::vector<cv::Mat> out = [] {
		std::vector<cv::Mat> v;
		cv::VideoCapture in(clip_path().string());
		cv::Mat bgr;
		while (int(v.size()) < kFrames && in.read(bgr)) {
			cv::Mat small;
			cv::resize(bgr, small, cv::Size(320, 240), 0, 0, cv::INTER_AREA);
			v.push_back(small);
		}
		return v;
	}();
	return out;
}

// Warms up on every frame, then times one frame an iteration, round the frames.
void run(benchmark::State &state, const std::function<void(const cv::Mat &, double)> &apply)
{
	const auto &in = frames();
	if (in.empty()) {
		state.SkipWithError(("no clip at " + clip_path().string()).c_str());
		return;
	}
	for (size_t i = 0; i < in.size(); ++i)
		apply(in[i], i % 2 == 0 ? -1.0 : 0.0);
	size_t i = 0;
	for (auto _ : state) {
		apply(in[i % in.size()], i % 2 == 0 ? -1.0 : 0.0);
		++i;
	}
	state.SetItemsProcessed(state.iterations() * 320 * 240);
}

void opencv(benchmark::State &state, bool one_thread)
{
	const int threads = cv::getNumThreads();
	if (one_thread)
		cv::setNumThreads(1);
	auto mog2 = cv::createBackgroundSubtractorMOG2(500, 16, true);
	cv::Mat mask;
	run(state, [&](const cv::Mat &bgr, double rate) {
		mog2->apply(bgr, mask, rate);
		benchmark::DoNotOptimize(mask.data);
	});
	cv::setNumThreads(threads);
}

void ours(benchmark::State &state, Isa isa, int threads)
{
	std::unique_ptr<handtrack::RowPool> pool;
	if (threads > 1)
		pool = std::make_unique<handtrack::RowPool>(threads);
	handtrack::GaussianMixtureBackground model(handtrack::GaussianMixtureParams{},
						   cv::Size(320, 240), pool.get(), isa);
	cv::Mat mask;
	run(state, [&](const cv::Mat &bgr, double rate) {
		model.apply(bgr, mask, rate);
		benchmark::DoNotOptimize(mask.data);
	});
}

// lbp_bench.cpp owns main(); these register before it calls Initialize.
const bool registered = [] {
	benchmark::RegisterBenchmark("mixture/opencv/320x240", opencv, false);
	benchmark::RegisterBenchmark("mixture/opencv_1thread/320x240", opencv, true);
	for (Isa isa : {Isa::Scalar, Isa::Sse2, Isa::Avx2, Isa::Neon}) {
		if (!handtrack::isa_available(isa))
			continue;
		const std::string name(to_string(isa));
		benchmark::RegisterBenchmark(("mixture/" + name + "/1thread/320x240").c_str(), ours,
					     isa, 1);
		benchmark::RegisterBenchmark(("mixture/" + name + "/2threads/320x240").c_str(),
					     ours, isa, 2);
	}
	return true;
}();

} // namespace
