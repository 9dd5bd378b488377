// Connected components with per-component moments on real skin masks: (a) what
// src/clusters.cpp does now, cv::connectedComponentsWithStats and then a
// moments pass over its label image (with OpenCV's default threads, and with
// one thread), (b) label_components_reference, (c) ComponentLabeller::label on
// each ISA this build and CPU can run. Each iteration labels every mask of the
// set once. Masks: frames 5, 20 and 35 of each eval clip, resized to 320x240 or
// 640x480 and thresholded for skin hues in HSV; $HANDTRACK_DATA, else
// ../shared/data from the working directory (skipped without it). Run pinned:
// taskset -c 0,1 build/bin/handtrack_bench --benchmark_filter=ccl
#include "handtrack/component_labeller.hpp"

#include "test_data.hpp"

#include <benchmark/benchmark.h>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace
{

using handtrack::Component;
using handtrack::Isa;

// The tracker's noise filter (ClusterConfig::noise_min_area).
constexpr int kMinArea = 10;

std::vector<cv::Mat> load_masks(cv::Size size)
{
	std::vector<cv::Mat> masks;
	cv::Mat resized;
	handtrack::test::for_eval_frames(
		{5, 20, 35}, [&](const std::string &, int, const cv::Mat &frame) {
			cv::resize(frame, resized, size, 0, 0, cv::INTER_AREA);
			masks.push_back(handtrack::test::skin_mask_by_hue(resized));
		});
	return masks;
}

const std::vector<cv::Mat> &masks(cv::Size size)
{
	static const std::vector<cv::Mat> small = load_masks({320, 240});
	static const std::vector<cv::Mat> large = load_masks({640, 480});
	return size.width == 320 ? small : large;
}

enum class Method { OpenCv, OpenCvOneThread, Reference, Labeller };

// As ClusterFinder::find: survivors renumbered 1..K in OpenCV's order, then one
// pass over the label image for the moments.
void opencv_components(const cv::Mat &mask, cv::Mat &labels, cv::Mat &stats, cv::Mat &centroids,
		       std::vector<int> &remap, std::vector<Component> &out)
{
	out.clear();
	const int n = cv::connectedComponentsWithStats(mask, labels, stats, centroids, 8, CV_32S);
	remap.assign(n, 0);
	for (int i = 1; i < n; ++i) {
		const int area = stats.at<int>(i, cv::CC_STAT_AREA);
		if (area < kMinArea)
			continue;
		Component c;
		c.area = area;
		c.box = cv::Rect(
			stats.at<int>(i, cv::CC_STAT_LEFT), stats.at<int>(i, cv::CC_STAT_TOP),
			stats.at<int>(i, cv::CC_STAT_WIDTH), stats.at<int>(i, cv::CC_STAT_HEIGHT));
		out.push_back(c);
		remap[i] = static_cast<int>(out.size());
	}
	for (int y = 0; y < labels.rows; ++y) {
		int *l = labels.ptr<int>(y);
		for (int x = 0; x < labels.cols; ++x) {
			if (!l[x])
				continue;
			const int k = remap[l[x]];
			l[x] = k;
			if (k)
				out[k - 1].moments.add(x, y);
		}
	}
}

void run(benchmark::State &state, Method method, Isa isa, cv::Size size)
{
	const std::vector<cv::Mat> &set = masks(size);
	if (set.empty()) {
		state.SkipWithError(
			("no eval clips under " + handtrack::test::data_dir().string()).c_str());
		return;
	}
	const int threads = cv::getNumThreads();
	if (method == Method::OpenCvOneThread)
		cv::setNumThreads(1);
	handtrack::ComponentLabeller labeller(size);
	cv::Mat labels, stats, centroids;
	std::vector<int> remap;
	std::vector<Component> out;
	std::size_t components = 0;
	for (auto _ : state) {
		components = 0;
		for (const cv::Mat &mask : set) {
			switch (method) {
			case Method::OpenCv:
			case Method::OpenCvOneThread:
				opencv_components(mask, labels, stats, centroids, remap, out);
				break;
			case Method::Reference:
				handtrack::label_components_reference(mask, kMinArea, labels, out);
				break;
			case Method::Labeller:
				labeller.label(mask, kMinArea, labels, out, isa);
				break;
			}
			components += out.size();
			benchmark::DoNotOptimize(out.data());
			benchmark::ClobberMemory();
		}
	}
	cv::setNumThreads(threads);
	state.counters["masks"] = static_cast<double>(set.size());
	state.counters["components"] = static_cast<double>(components);
	state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(set.size()));
}

// "ccl/<method>/<width>x<height>", built by appending: GCC 12 warns
// falsely (-Wrestrict, its bug 105651) on a literal + std::string at -O2.
std::string benchmark_name(std::string_view method, cv::Size size)
{
	std::string name = "ccl/";
	name += method;
	name += '/';
	name += std::to_string(size.width);
	name += 'x';
	name += std::to_string(size.height);
	return name;
}

// Registered before main (lbp_bench.cpp's) runs; the masks load at the first
// benchmark that needs them, so a filtered run does not decode the clips.
[[maybe_unused]] const bool registered = [] {
	for (cv::Size size : {cv::Size(320, 240), cv::Size(640, 480)}) {
		benchmark::RegisterBenchmark(benchmark_name("opencv_moments", size).c_str(), run,
					     Method::OpenCv, Isa::Scalar, size);
		benchmark::RegisterBenchmark(benchmark_name("opencv_moments_1thread", size).c_str(),
					     run, Method::OpenCvOneThread, Isa::Scalar, size);
		benchmark::RegisterBenchmark(benchmark_name("reference", size).c_str(), run,
					     Method::Reference, Isa::Scalar, size);
		for (Isa isa : {Isa::Scalar, Isa::Sse2, Isa::Avx2, Isa::Neon}) {
			// isa_available runs before main: GCC's CPU feature data
			// is set up by a libgcc constructor of higher priority
			// than any ordinary static initialiser.
			if (!handtrack::isa_available(isa))
				continue;
			std::string method = "labeller_";
			method += to_string(isa);
			benchmark::RegisterBenchmark(benchmark_name(method, size).c_str(), run,
						     Method::Labeller, isa, size);
		}
	}
	return true;
}();

} // namespace
