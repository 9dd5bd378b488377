// The learning phase's costs: a lookup in a hand's feature database (FLANN
// KD-trees, and exact search) with and without the rebuild that follows a change, against
// OpenCV's brute-force matcher on the same rows (the baseline, same process),
// and one SIFT run on a hand-sized region. Descriptors are SIFT's on a real
// frame of the eval data when present (random otherwise: the KD-trees do
// worse on random rows than on real ones). Run pinned: taskset -c 0,1.
#include "handtrack/feature_database.hpp"

#include <benchmark/benchmark.h>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <cstdlib>
#include <filesystem>
#include <string>

namespace
{

using handtrack::FeatureDatabase;

// A 640x480 grey frame: the first of ppl_sgb_example (640x480), else noise.
const cv::Mat &frame()
{
	static const cv::Mat f = [] {
		const char *env = std::getenv("HANDTRACK_DATA");
		const std::filesystem::path data = env ? env : "../shared/data";
		cv::VideoCapture in((data / "eval/clips/ppl_sgb_example.mp4").string());
		cv::Mat bgr, grey;
		if (in.read(bgr) && bgr.cols == 640 && bgr.rows == 480) {
			cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
			return grey;
		}
		grey.create(480, 640, CV_8U);
		cv::RNG(5).fill(grey, cv::RNG::UNIFORM, 0, 256);
		cv::GaussianBlur(grey, grey, cv::Size(), 2.0);
		return grey;
	}();
	return f;
}

// rows descriptors: SIFT on the frame, then random ones if it has too few.
cv::Mat descriptors(int rows)
{
	cv::Ptr<cv::SIFT> sift = cv::SIFT::create();
	std::vector<cv::KeyPoint> k;
	cv::Mat d;
	sift->detectAndCompute(frame(), cv::noArray(), k, d);
	if (d.rows < rows) {
		cv::Mat extra(rows - d.rows, FeatureDatabase::kDescriptorSize, CV_32F);
		cv::RNG(9).fill(extra, cv::RNG::UNIFORM, 0, 128);
		d.push_back(extra);
	}
	return d.rowRange(0, rows).clone();
}

constexpr int kQueries = 40; // about one hand region's keypoints

// changed: one new feature before each lookup. rebuild_fraction 0 rebuilds the
// index every time (the cost of a rebuild); 0.25 is the shipped policy
// (rebuilt once per size/4 new features, brute force over those until then).
void database_lookup(benchmark::State &state, bool changed, double rebuild_fraction)
{
	const int size = int(state.range(0));
	const cv::Mat rows = descriptors(2 * size + kQueries);
	FeatureDatabase db(size, 4, 32, rebuild_fraction);
	db.add(rows.rowRange(0, size), nullptr, 0);
	const cv::Mat queries = rows.rowRange(size, size + kQueries);
	std::vector<handtrack::FeatureMatch> found;
	std::int64_t now = 1;
	int next = 0;
	for (auto _ : state) {
		if (changed) {
			const int r = size + kQueries + next;
			next = (next + 1) % size;
			db.add(rows.rowRange(r, r + 1), nullptr, now++);
		}
		db.nearest(queries, found);
		benchmark::DoNotOptimize(found.data());
	}
	state.SetItemsProcessed(state.iterations() * kQueries);
}

// Exact search (trees 0, the default preset's): handtrack's loop over every live entry.
void exact_lookup(benchmark::State &state)
{
	const int size = int(state.range(0));
	const cv::Mat rows = descriptors(size + kQueries);
	FeatureDatabase db(size, 0, 1);
	db.add(rows.rowRange(0, size), nullptr, 0);
	const cv::Mat queries = rows.rowRange(size, size + kQueries);
	std::vector<handtrack::FeatureMatch> found;
	for (auto _ : state) {
		db.nearest(queries, found);
		benchmark::DoNotOptimize(found.data());
	}
	state.SetItemsProcessed(state.iterations() * kQueries);
}

void brute_force_lookup(benchmark::State &state)
{
	const int size = int(state.range(0));
	const cv::Mat rows = descriptors(size + kQueries);
	const cv::Mat stored = rows.rowRange(0, size).clone();
	const cv::Mat queries = rows.rowRange(size, size + kQueries).clone();
	cv::BFMatcher matcher(cv::NORM_L2);
	std::vector<cv::DMatch> found;
	for (auto _ : state) {
		matcher.match(queries, stored, found);
		benchmark::DoNotOptimize(found.data());
	}
	state.SetItemsProcessed(state.iterations() * kQueries);
}

void sift_region(benchmark::State &state)
{
	// A 128x120 region about the frame's centre: a hand box enlarged by a quarter.
	const cv::Mat region = frame()(cv::Rect(256, 180, 128, 120)).clone();
	cv::Ptr<cv::SIFT> sift = cv::SIFT::create();
	std::vector<cv::KeyPoint> k;
	cv::Mat d;
	for (auto _ : state) {
		sift->detectAndCompute(region, cv::noArray(), k, d);
		benchmark::DoNotOptimize(d.data);
	}
}

} // namespace

BENCHMARK_CAPTURE(database_lookup, unchanged, false, 0.25)->Arg(500)->Arg(2000);
BENCHMARK_CAPTURE(database_lookup, changed_rebuild_every_time, true, 0.0)->Arg(500)->Arg(2000);
BENCHMARK_CAPTURE(database_lookup, changed_shipped_policy, true, 0.25)->Arg(500)->Arg(2000);
BENCHMARK(exact_lookup)->Arg(500)->Arg(2000);
BENCHMARK(brute_force_lookup)->Arg(500)->Arg(2000);
BENCHMARK(sift_region);
