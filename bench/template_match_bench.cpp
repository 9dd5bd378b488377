// Carrying a hand through a merge (HandTracker::match_template): TemplateMatcher::best
// against cv::matchTemplate(TM_CCOEFF_NORMED) + cv::minMaxLoc, as the reference kernels run
// it, on a real grey frame (frame 30 of each eval clip at 320x240, the default preset's
// processing size). The template is a hand-sized patch from the frame's centre; the window,
// as the tracker cuts it, the template plus half its larger side on every side. Each
// iteration matches once per clip. "ours" runs the fastest kernel this CPU has, "ours_scalar"
// the scalar oracle. Run pinned:
// taskset -c 0,1 build/bin/handtrack_bench --benchmark_filter=template_match
#include "handtrack/template_match.hpp"

#include "test_data.hpp"

#include <benchmark/benchmark.h>
#include <opencv2/imgproc.hpp>

#include <string>
#include <vector>

namespace
{

const std::vector<cv::Mat> &grey_frames()
{
	static const std::vector<cv::Mat> frames = [] {
		std::vector<cv::Mat> out;
		cv::Mat small, grey;
		handtrack::test::for_eval_frames(
			{30}, [&](const std::string &, int, const cv::Mat &frame) {
				cv::resize(frame, small, {320, 240}, 0, 0, cv::INTER_AREA);
				cv::cvtColor(small, grey, cv::COLOR_BGR2GRAY);
				out.push_back(grey.clone());
			});
		return out;
	}();
	return frames;
}

void run(benchmark::State &state, bool ours, handtrack::Isa isa, cv::Size templ_size)
{
	const std::vector<cv::Mat> &frames = grey_frames();
	if (frames.empty()) {
		state.SkipWithError("no eval clips (HANDTRACK_DATA)");
		return;
	}
	const int margin = std::max(templ_size.width, templ_size.height) / 2;
	const cv::Point at(160 - templ_size.width / 2, 120 - templ_size.height / 2);
	const cv::Rect templ_rect(at, templ_size);
	const cv::Rect window(at.x - margin, at.y - margin, templ_size.width + 2 * margin,
			      templ_size.height + 2 * margin);
	handtrack::TemplateMatcher matcher;
	matcher.reserve({320, 240});
	cv::Mat scores;
	for (auto _ : state)
		for (const cv::Mat &grey : frames) {
			// Shifted by 3 pixels, so the best place is not the window's centre.
			const cv::Mat templ = grey(templ_rect + cv::Point(3, -3));
			if (ours) {
				handtrack::TemplateMatch m;
				matcher.best(grey(window), templ, m, isa);
				benchmark::DoNotOptimize(m);
			} else {
				cv::matchTemplate(grey(window), templ, scores,
						  cv::TM_CCOEFF_NORMED);
				double best = 0;
				cv::Point where;
				cv::minMaxLoc(scores, nullptr, &best, nullptr, &where);
				benchmark::DoNotOptimize(where);
			}
		}
	state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(frames.size()));
}

[[maybe_unused]] const bool registered = [] {
	for (const cv::Size size : {cv::Size(40, 43), cv::Size(60, 63)}) {
		const std::string s =
			"/" + std::to_string(size.width) + "x" + std::to_string(size.height);
		benchmark::RegisterBenchmark(("template_match/ours" + s).c_str(), run, true,
					     handtrack::best_isa(), size);
		benchmark::RegisterBenchmark(("template_match/ours_scalar" + s).c_str(), run, true,
					     handtrack::Isa::Scalar, size);
		benchmark::RegisterBenchmark(("template_match/opencv" + s).c_str(), run, false,
					     handtrack::best_isa(), size);
	}
	return true;
}();

} // namespace
