// The clusters stage's closing (ClusterConfig::fill_skin_radius) on real skin masks:
// Morphology::close against cv::morphologyEx(MORPH_CLOSE), with OpenCV's default threads and
// with one, for the default preset's radius (1: a 3x3 ellipse) and a wider one (4: 9x9, the
// van Herk/Gil-Werman path for its middle rows). Both give the same pixels
// (tests/morphology_test.cpp). Each iteration closes every mask of the set once; masks as in
// ccl_bench.cpp, at 320x240 (the default preset's processing size). Run pinned:
// taskset -c 0,1 build/bin/handtrack_bench --benchmark_filter=closing
#include "handtrack/morphology.hpp"

#include "test_data.hpp"

#include <benchmark/benchmark.h>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include <string>
#include <vector>

namespace
{

const std::vector<cv::Mat> &skin_masks()
{
	static const std::vector<cv::Mat> masks = [] {
		std::vector<cv::Mat> out;
		cv::Mat resized;
		handtrack::test::for_eval_frames(
			{5, 20, 35}, [&](const std::string &, int, const cv::Mat &frame) {
				cv::resize(frame, resized, {320, 240}, 0, 0, cv::INTER_AREA);
				out.push_back(handtrack::test::skin_mask_by_hue(resized));
			});
		return out;
	}();
	return masks;
}

enum class Closing { Ours, OpenCv, OpenCvOneThread };

void run(benchmark::State &state, Closing method, int radius)
{
	const std::vector<cv::Mat> &set = skin_masks();
	if (set.empty()) {
		state.SkipWithError("no eval clips (HANDTRACK_DATA)");
		return;
	}
	// As the tracker makes it.
	const cv::Mat element =
		cv::getStructuringElement(cv::MORPH_ELLIPSE, {2 * radius + 1, 2 * radius + 1});
	handtrack::Morphology ours(element);
	const int threads = cv::getNumThreads();
	if (method == Closing::OpenCvOneThread)
		cv::setNumThreads(1);
	cv::Mat out;
	for (auto _ : state)
		for (const cv::Mat &mask : set) {
			if (method == Closing::Ours)
				ours.close(mask, out);
			else
				cv::morphologyEx(mask, out, cv::MORPH_CLOSE, element);
			benchmark::DoNotOptimize(out.data);
			benchmark::ClobberMemory();
		}
	cv::setNumThreads(threads);
	state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(set.size()));
}

[[maybe_unused]] const bool registered = [] {
	for (int radius : {1, 4}) {
		const std::string r = "/r" + std::to_string(radius);
		benchmark::RegisterBenchmark(("closing/ours" + r).c_str(), run, Closing::Ours,
					     radius);
		benchmark::RegisterBenchmark(("closing/opencv" + r).c_str(), run, Closing::OpenCv,
					     radius);
		benchmark::RegisterBenchmark(("closing/opencv_1thread" + r).c_str(), run,
					     Closing::OpenCvOneThread, radius);
	}
	return true;
}();

} // namespace
