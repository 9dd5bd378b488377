// The face stage's Haar cascade: cv::CascadeClassifier::detectMultiScale (with OpenCV's
// default threads, and with one) against handtrack::HaarCascade::detect (one thread, and
// two bands on a RowPool of 2), on
// the same grey frames: frames 5, 20 and 35 of each eval clip at 320x240 and 640x480, the
// whole image with the default preset's parameters (scale 1.1, 3 neighbours, min 24 px
// at 320x240). Each iteration searches every frame once. Run pinned:
// taskset -c 0,1 build/bin/handtrack_bench --benchmark_filter=cascade
#include "handtrack/haar_cascade.hpp"

#include "test_data.hpp"

#include <benchmark/benchmark.h>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/objdetect.hpp>

#include <string>
#include <vector>

namespace
{

const char *const kCascade = "/usr/share/opencv4/haarcascades/haarcascade_frontalface_default.xml";

std::vector<cv::Mat> load_frames(cv::Size size)
{
	std::vector<cv::Mat> frames;
	handtrack::test::for_eval_frames({5, 20, 35},
					 [&](const std::string &, int, const cv::Mat &bgr) {
						 cv::Mat grey, g;
						 cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
						 cv::resize(grey, g, size, 0, 0, cv::INTER_AREA);
						 frames.push_back(g);
					 });
	return frames;
}

const std::vector<cv::Mat> &frames(int width)
{
	static const std::vector<cv::Mat> small = load_frames({320, 240});
	static const std::vector<cv::Mat> large = load_frames({640, 480});
	return width == 320 ? small : large;
}

enum class Method { OpenCv, OpenCvOneThread, Ours, OursRowPool };

void BM_cascade(benchmark::State &state, Method method)
{
	const int width = int(state.range(0));
	const std::vector<cv::Mat> &set = frames(width);
	if (set.empty()) {
		state.SkipWithError("no eval clips (HANDTRACK_DATA)");
		return;
	}
	const cv::Size min_size(24 * width / 320, 24 * width / 320);
	cv::CascadeClassifier reference(kCascade);
	handtrack::HaarCascade ours;
	ours.load(kCascade);
	handtrack::RowPool pool(2);
	const int threads = cv::getNumThreads();
	if (method == Method::OpenCvOneThread)
		cv::setNumThreads(1);
	std::vector<cv::Rect> out;
	long faces = 0;
	for (auto _ : state)
		for (const cv::Mat &g : set) {
			if (method == Method::Ours)
				ours.detect(g, out, 1.1, 3, min_size);
			else if (method == Method::OursRowPool)
				ours.detect(g, out, 1.1, 3, min_size, cv::Size(), &pool);
			else
				reference.detectMultiScale(g, out, 1.1, 3, 0, min_size);
			faces += long(out.size());
		}
	cv::setNumThreads(threads);
	state.counters["frames"] = double(set.size());
	state.counters["faces/iter"] = double(faces) / double(state.iterations());
}

BENCHMARK_CAPTURE(BM_cascade, opencv, Method::OpenCv)
	->Arg(320)
	->Arg(640)
	->Unit(benchmark::kMillisecond)
	->UseRealTime();
BENCHMARK_CAPTURE(BM_cascade, opencv_1thread, Method::OpenCvOneThread)
	->Arg(320)
	->Arg(640)
	->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_cascade, ours, Method::Ours)
	->Arg(320)
	->Arg(640)
	->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_cascade, ours_2bands, Method::OursRowPool)
	->Arg(320)
	->Arg(640)
	->Unit(benchmark::kMillisecond)
	->UseRealTime();

} // namespace
