#include "handtrack/clip_runner.hpp"

#include "handtrack/tracker.hpp"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cstdio>
#include <filesystem>

namespace handtrack
{

void draw_overlay(const cv::Mat &frame, const cv::Mat &skin, const FrameResult &r,
		  const std::optional<SceneTruth> &truth, cv::Mat &out)
{
	frame.copyTo(out);
	if (!skin.empty()) {
		cv::Mat s;
		cv::resize(skin, s, frame.size(), 0, 0, cv::INTER_NEAREST);
		out.setTo(cv::Scalar(255, 0, 255), s);
		cv::addWeighted(frame, 0.6, out, 0.4, 0, out);
	}
	if (r.face)
		cv::rectangle(out, *r.face,
			      r.face_detected_this_frame ? cv::Scalar(255, 255, 0)
							 : cv::Scalar(128, 128, 0),
			      2);
	const cv::Scalar colour[2] = {cv::Scalar(255, 0, 0), cv::Scalar(0, 0, 255)};
	for (Side s : kSides) {
		const HandEstimate &h = r.hand(s);
		if (!h.has_position)
			continue;
		const Ellipse &e = h.ellipse;
		cv::ellipse(out, cv::Point2d(e.cx, e.cy), cv::Size2d(e.alpha, e.beta),
			    e.theta * 180.0 / M_PI, 0, 360, colour[index(s)],
			    h.state == HandState::Lost ? 1 : 2);
		cv::putText(out, std::string(side_name(s)) + " " + state_name(h.state),
			    cv::Point(int(e.cx) + 6, int(e.cy)), cv::FONT_HERSHEY_SIMPLEX, 0.4,
			    colour[index(s)], 1);
	}
	if (truth) {
		const HandTruth *t[2] = {&truth->right, &truth->left};
		for (int i = 0; i < 2; ++i)
			if (t[i]->visible)
				cv::drawMarker(out, t[i]->centre, colour[i], cv::MARKER_CROSS, 10,
					       1);
	}
}

bool run_source(const Config &config, const std::string &uri, ClipRun &out, std::string *error,
		const std::function<void(long, long)> &on_frame, const std::string &debug_dir)
{
	auto source = open_source(uri, error);
	if (!source)
		return false;
	auto tracker = Tracker::create(config, error);
	if (!tracker)
		return false;
	if (!debug_dir.empty())
		std::filesystem::create_directories(debug_dir);
	out = ClipRun{};
	cv::Mat frame, overlay;
	FrameInfo info;
	const long total = source->frame_count();
	while (source->read(frame, info)) {
		FrameResult r = tracker->process(frame);
		FramePositions p;
		for (Side s : kSides)
			if (r.hand(s).has_position)
				p[index(s)] =
					cv::Point2d(r.hand(s).ellipse.cx, r.hand(s).ellipse.cy);
		out.faces_detected += r.face_detected_this_frame;
		if (info.truth)
			out.truth.push_back(*info.truth);
		if (!debug_dir.empty()) {
			draw_overlay(frame, tracker->debug().labels > 0, r, info.truth, overlay);
			char name[32];
			std::snprintf(name, sizeof name, "/%04ld.png", long(r.frame));
			cv::imwrite(debug_dir + name, overlay);
			// The raw stage outputs beside the overlay, at processing size.
			std::snprintf(name, sizeof name, "/%04ld_skin.png", long(r.frame));
			cv::imwrite(debug_dir + name, tracker->debug().skin_prob);
			std::snprintf(name, sizeof name, "/%04ld_fg.png", long(r.frame));
			cv::imwrite(debug_dir + name, tracker->debug().foreground);
		}
		out.positions.push_back(p);
		out.results.push_back(r);
		out.stats = tracker->stats();
		if (on_frame)
			on_frame(long(out.positions.size()), total);
	}
	return true;
}

} // namespace handtrack
