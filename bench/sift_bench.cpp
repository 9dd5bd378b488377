// The learning stage's SIFT: cv::SIFT::detectAndCompute (at one OpenCV thread, as ours runs)
// against handtrack::Sift::detect_and_compute on the same grey hand regions
// (tests/hand_crops.hpp: 96, 128 and 160 px squares around the labelled hands of frames 5,
// 20 and 35 of each eval clip): /0 all 43, /160 the 160 px ones. Each iteration runs on
// every region once. Run pinned:
// taskset -c 0,1 build/bin/handtrack_bench --benchmark_filter=sift
#include "handtrack/sift.hpp"

#include "hand_crops.hpp"

#include <benchmark/benchmark.h>
#include <opencv2/core/utility.hpp>
#include <opencv2/features2d.hpp>

#include <algorithm>
#include <vector>

namespace
{

// All regions (side 0), or those of one longer side.
const std::vector<cv::Mat> &crops(int side)
{
	static const std::vector<cv::Mat> all = handtrack::test::hand_crops();
	static std::vector<cv::Mat> one;
	static int one_side = -1;
	if (side == 0)
		return all;
	if (side != one_side) {
		one.clear();
		for (const cv::Mat &c : all)
			if (std::max(c.cols, c.rows) == side)
				one.push_back(c);
		one_side = side;
	}
	return one;
}

void BM_sift_opencv(benchmark::State &state)
{
	const std::vector<cv::Mat> &set = crops(int(state.range(0)));
	if (set.empty()) {
		state.SkipWithError("no eval clips (HANDTRACK_DATA)");
		return;
	}
	const int threads = cv::getNumThreads();
	cv::setNumThreads(1);
	cv::Ptr<cv::SIFT> sift = cv::SIFT::create(0, 3, 0.04);
	std::vector<cv::KeyPoint> keypoints;
	cv::Mat descriptors;
	long found = 0;
	for (auto _ : state)
		for (const cv::Mat &g : set) {
			sift->detectAndCompute(g, cv::noArray(), keypoints, descriptors);
			found += long(keypoints.size());
		}
	cv::setNumThreads(threads);
	state.counters["regions"] = double(set.size());
	state.counters["keypoints/iter"] = double(found) / double(state.iterations());
}

void BM_sift_ours(benchmark::State &state)
{
	const std::vector<cv::Mat> &set = crops(int(state.range(0)));
	if (set.empty()) {
		state.SkipWithError("no eval clips (HANDTRACK_DATA)");
		return;
	}
	handtrack::Sift sift(handtrack::SiftParams{}, cv::Size(160, 160));
	std::vector<cv::KeyPoint> keypoints;
	cv::Mat descriptors;
	long found = 0;
	for (auto _ : state)
		for (const cv::Mat &g : set)
			found += sift.detect_and_compute(g, keypoints, descriptors);
	state.counters["regions"] = double(set.size());
	state.counters["keypoints/iter"] = double(found) / double(state.iterations());
}

BENCHMARK(BM_sift_opencv)->Arg(0)->Arg(160)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_sift_ours)->Arg(0)->Arg(160)->Unit(benchmark::kMillisecond);

} // namespace
