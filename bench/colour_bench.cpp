// The skin stage's per-frame colour work on real frames (ppl_sgb_example,
// eight frames spread over the clip, resized to 320x240 and 640x480):
// - opencv_loops: cvtColor GRAY + cvtColor HSV + the histogram loop of
//   SkinModel::observe_frame + the table loop of SkinModel::segment (prob only),
//   as the tracker does today; _1thread: the same with cv::setNumThreads(1),
//   since cvtColor may split a frame over OpenCV's threads and ours does not;
// - opencv_calc: the two cvtColor + cv::calcHist + cv::calcBackProject;
// - reference: colour_bins_reference + back_project_reference;
// - fused/<isa>: ColourBinner::convert + back_project (convert/ and
//   back_project/ time the two apart).
// The speed-up is opencv_loops' time over fused/<isa>'s. Run pinned:
// taskset -c 0,1 handtrack_bench --benchmark_filter=colour/
#include "bench_data.hpp"
#include "handtrack/colour_bins.hpp"
#include "handtrack/config.hpp"

#include <benchmark/benchmark.h>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

namespace
{

using handtrack::Isa;
using handtrack::SkinBinning;

constexpr int kFrames = 8;

std::filesystem::path clip_path()
{
	return handtrack::bench::example_clip();
}

// Empty when the clip is absent.
const std::vector<cv::Mat> &frames(cv::Size size)
{
	static std::vector<std::vector<cv::Mat>> cache;
	static std::vector<cv::Size> sizes;
	for (std::size_t i = 0; i < sizes.size(); ++i)
		if (sizes[i] == size)
			return cache[i];
	std::vector<cv::Mat> out;
	cv::VideoCapture in(clip_path().string());
	const int total = std::max(1, int(in.get(cv::CAP_PROP_FRAME_COUNT)));
	cv::Mat bgr;
	for (int index = 0; in.read(bgr) && int(out.size()) < kFrames; ++index) {
		if (index % std::max(1, total / kFrames) != 0)
			continue;
		cv::Mat resized;
		cv::resize(bgr, resized, size, 0, 0, cv::INTER_AREA);
		out.push_back(resized);
	}
	sizes.push_back(size);
	cache.push_back(out);
	return cache.back();
}

SkinBinning binning()
{
	return SkinBinning::from(handtrack::Config::defaults().skin);
}

// A plausible probability table: the first frame's histogram scaled to 255.
std::vector<std::uint8_t> lut_for(const cv::Mat &bgr, const SkinBinning &b)
{
	std::vector<std::int32_t> counts(b.bin_count());
	cv::Mat grey, bins;
	handtrack::colour_bins_reference(bgr, b, grey, bins, counts);
	const int top = std::max(1, *std::max_element(counts.begin(), counts.end()));
	std::vector<std::uint8_t> lut(counts.size());
	for (std::size_t i = 0; i < counts.size(); ++i)
		lut[i] = cv::saturate_cast<std::uint8_t>(255.0 * counts[i] / top);
	return lut;
}

// Runs step(frame) over the frames in turn; pixels per second.
void run(benchmark::State &state, cv::Size size,
	 const std::function<void(const cv::Mat &, const std::vector<std::uint8_t> &)> &step)
{
	const std::vector<cv::Mat> &f = frames(size);
	if (f.empty()) {
		state.SkipWithError(
			("no frames from " + clip_path().string() + " (set HANDTRACK_DATA)")
				.c_str());
		return;
	}
	const std::vector<std::uint8_t> lut = lut_for(f[0], binning());
	std::size_t i = 0;
	for (auto _ : state) {
		step(f[i], lut);
		i = (i + 1) % f.size();
		benchmark::ClobberMemory();
	}
	state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(size.area()));
}

// SkinModel's loops, as in src/skin_model.cpp (accumulate, segment).
struct OpencvWay {
	SkinBinning b = binning();
	cv::Mat grey, hsv, hist, lut_mat, prob;

	void operator()(const cv::Mat &bgr, const std::vector<std::uint8_t> &lut)
	{
		if (lut_mat.empty())
			cv::Mat(b.hue_bins, b.sat_bins, CV_8U,
				const_cast<std::uint8_t *>(lut.data()))
				.copyTo(lut_mat);
		cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
		cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
		hist.create(b.hue_bins, b.sat_bins, CV_32F);
		hist.setTo(0);
		prob.create(hsv.size(), CV_8U);
		for (int y = 0; y < hsv.rows; ++y) {
			const cv::Vec3b *p = hsv.ptr<cv::Vec3b>(y);
			for (int x = 0; x < hsv.cols; ++x) {
				if (p[x][2] < b.min_value || p[x][1] < b.min_saturation)
					continue;
				const int hb = std::min(b.hue_bins - 1, p[x][0] * b.hue_bins / 180);
				const int sb = p[x][1] * b.sat_bins / 256;
				hist.at<float>(hb, sb) += 1.0f;
			}
		}
		for (int y = 0; y < hsv.rows; ++y) {
			const cv::Vec3b *p = hsv.ptr<cv::Vec3b>(y);
			std::uint8_t *o = prob.ptr<std::uint8_t>(y);
			for (int x = 0; x < hsv.cols; ++x) {
				std::uint8_t v = 0;
				if (p[x][2] >= b.min_value && p[x][1] >= b.min_saturation) {
					const int h = std::min(b.hue_bins - 1,
							       p[x][0] * b.hue_bins / 180);
					const int s = p[x][1] * b.sat_bins / 256;
					v = lut_mat.at<std::uint8_t>(h, s);
				}
				o[x] = v;
			}
		}
		benchmark::DoNotOptimize(prob.data);
		benchmark::DoNotOptimize(grey.data);
	}
};

void opencv_loops(benchmark::State &state, cv::Size size, bool one_thread)
{
	const int threads = cv::getNumThreads();
	if (one_thread)
		cv::setNumThreads(1);
	OpencvWay way;
	run(state, size, std::ref(way));
	cv::setNumThreads(threads);
}

void opencv_calc(benchmark::State &state, cv::Size size)
{
	const SkinBinning b = binning();
	cv::Mat grey, hsv, hist, prob;
	const int channels[] = {0, 1};
	const int bins[] = {b.hue_bins, b.sat_bins};
	const float hue[] = {0, 180}, sat[] = {0, 256};
	const float *ranges[] = {hue, sat};
	run(state, size, [&](const cv::Mat &bgr, const std::vector<std::uint8_t> &) {
		cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
		cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
		cv::calcHist(&hsv, 1, channels, cv::Mat(), hist, 2, bins, ranges);
		cv::calcBackProject(&hsv, 1, channels, hist, prob, ranges);
		benchmark::DoNotOptimize(prob.data);
	});
}

void reference(benchmark::State &state, cv::Size size)
{
	const SkinBinning b = binning();
	cv::Mat grey, bins, prob;
	std::vector<std::int32_t> counts(b.bin_count());
	run(state, size, [&](const cv::Mat &bgr, const std::vector<std::uint8_t> &lut) {
		handtrack::colour_bins_reference(bgr, b, grey, bins, counts);
		handtrack::back_project_reference(bins, lut, prob);
		benchmark::DoNotOptimize(prob.data);
	});
}

enum class Part { Both, Convert, BackProject };

void fused(benchmark::State &state, cv::Size size, Isa isa, Part part)
{
	handtrack::ColourBinner binner(binning(), size);
	cv::Mat grey, bins, prob;
	std::vector<std::int32_t> counts(binner.binning().bin_count());
	if (part == Part::BackProject && !frames(size).empty())
		binner.convert(frames(size)[0], grey, bins, counts, isa);
	run(state, size, [&](const cv::Mat &bgr, const std::vector<std::uint8_t> &lut) {
		if (part != Part::BackProject)
			binner.convert(bgr, grey, bins, counts, isa);
		if (part != Part::Convert)
			handtrack::back_project(bins, lut, prob, isa);
		benchmark::DoNotOptimize(counts.data());
		benchmark::DoNotOptimize(prob.data);
	});
}

// lbp_bench.cpp owns main(); these register before it calls Initialize.
const bool registered = [] {
	for (const cv::Size size : {cv::Size(320, 240), cv::Size(640, 480)}) {
		std::ostringstream dims;
		dims << "/" << size.width << "x" << size.height;
		const std::string suffix = dims.str();
		benchmark::RegisterBenchmark(("colour/opencv_loops" + suffix).c_str(), opencv_loops,
					     size, false);
		benchmark::RegisterBenchmark(("colour/opencv_loops_1thread" + suffix).c_str(),
					     opencv_loops, size, true);
		benchmark::RegisterBenchmark(("colour/opencv_calc" + suffix).c_str(), opencv_calc,
					     size);
		benchmark::RegisterBenchmark(("colour/reference" + suffix).c_str(), reference,
					     size);
		for (Isa isa : {Isa::Scalar, Isa::Sse2, Isa::Avx2, Isa::Neon}) {
			if (!handtrack::isa_available(isa))
				continue;
			const std::string name(to_string(isa));
			benchmark::RegisterBenchmark(("colour/fused/" + name + suffix).c_str(),
						     fused, size, isa, Part::Both);
			benchmark::RegisterBenchmark(("colour/convert/" + name + suffix).c_str(),
						     fused, size, isa, Part::Convert);
			benchmark::RegisterBenchmark(
				("colour/back_project/" + name + suffix).c_str(), fused, size, isa,
				Part::BackProject);
		}
	}
	return true;
}();

} // namespace
