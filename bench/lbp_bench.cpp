// LBP throughput: every variant on the scalar reference and on each ISA this
// build and CPU can run, for a 640x480 frame and a 40x30 hand patch (the size
// hand_features works on). Run pinned, e.g. taskset -c 0,1 handtrack_bench;
// the SIMD speed-up is the reference's time over the ISA's.
#include "handtrack/lbp.hpp"

#include <benchmark/benchmark.h>

#include <string>

namespace
{

using handtrack::Isa;
using handtrack::LbpVariant;

cv::Mat random_grey(int cols, int rows)
{
	cv::Mat grey(rows, cols, CV_8UC1);
	cv::RNG rng(20240611);
	rng.fill(grey, cv::RNG::UNIFORM, 0, 256);
	return grey;
}

// ref: lbp_reference rather than lbp(..., Isa::Scalar), so the oracle's own
// entry point is what is timed.
void run(benchmark::State &state, LbpVariant v, Isa isa, bool ref, int cols, int rows)
{
	const cv::Mat grey = random_grey(cols, rows);
	cv::Mat codes;
	for (auto _ : state) {
		if (ref)
			handtrack::lbp_reference(grey, v, codes);
		else
			handtrack::lbp(grey, v, codes, isa);
		benchmark::DoNotOptimize(codes.data);
		benchmark::ClobberMemory();
	}
	state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(grey.total()));
	state.SetBytesProcessed(state.iterations() * static_cast<int64_t>(grey.total()));
}

} // namespace

int main(int argc, char **argv)
{
	struct Size {
		int cols, rows;
	};
	for (LbpVariant v : {LbpVariant::Original, LbpVariant::Extended, LbpVariant::Uniform}) {
		for (Size size : {Size{640, 480}, Size{40, 30}}) {
			const std::string suffix =
				std::to_string(size.cols) + "x" + std::to_string(size.rows);
			const std::string prefix = "lbp/" + std::string(to_string(v)) + "/";
			benchmark::RegisterBenchmark((prefix + "reference/" + suffix).c_str(), run,
						     v, Isa::Scalar, true, size.cols, size.rows);
			for (Isa isa : {Isa::Sse2, Isa::Avx2, Isa::Neon}) {
				if (!handtrack::isa_available(isa))
					continue;
				benchmark::RegisterBenchmark(
					(prefix + std::string(to_string(isa)) + "/" + suffix)
						.c_str(),
					run, v, isa, false, size.cols, size.rows);
			}
		}
	}
	benchmark::Initialize(&argc, argv);
	if (benchmark::ReportUnrecognizedArguments(argc, argv))
		return 1;
	benchmark::RunSpecifiedBenchmarks();
	benchmark::Shutdown();
	return 0;
}
