#include "handtrack/source.hpp"

#include "handtrack/file_source.hpp"
#include "handtrack/recording.hpp"

#include "libcamera_source.hpp"
#include "v4l2_source.hpp"

#include <opencv2/imgproc.hpp>

#include <chrono>

namespace handtrack
{

namespace
{

std::int64_t steady_now_ns()
{
	return std::chrono::duration_cast<std::chrono::nanoseconds>(
		       std::chrono::steady_clock::now().time_since_epoch())
		.count();
}

class SyntheticSource : public FrameSource
{
public:
	explicit SyntheticSource(std::string_view scene) : scene_(scene) {}
	bool read(cv::Mat &bgr, FrameInfo &info) override
	{
		if (next_ >= scene_.frame_count())
			return false;
		SceneTruth truth;
		scene_.render(next_, bgr, truth, buffers_);
		info.sequence = next_++;
		info.timestamp_ns = steady_now_ns();
		info.truth = truth;
		return true;
	}
	// Opening the scene again would render its backgrounds and textures again: 10 MB above
	// the daemon's running resident set, at every loop.
	bool rewind() override
	{
		next_ = 0;
		return true;
	}
	std::string describe() const override { return "synthetic:" + scene_.name(); }
	double fps() const override { return scene_.fps(); }
	cv::Size size() const override { return scene_.size(); }
	long frame_count() const override { return scene_.frame_count(); }

private:
	SyntheticScene scene_;
	SyntheticScene::Buffers buffers_;
	int next_ = 0;
};

class ResizedSource : public FrameSource
{
public:
	ResizedSource(std::unique_ptr<FrameSource> inner, cv::Size size)
	    : inner_(std::move(inner)), size_(size), scratch_(inner_->size(), CV_8UC3)
	{
	}
	bool read(cv::Mat &bgr, FrameInfo &info) override
	{
		if (!inner_->read(scratch_, info))
			return false;
		bgr.create(size_, CV_8UC3);
		cv::resize(scratch_, bgr, size_, 0, 0, cv::INTER_AREA);
		if (info.truth) {
			const double kx = double(size_.width) / scratch_.cols;
			const double ky = double(size_.height) / scratch_.rows;
			for (HandTruth *h : {&info.truth->right, &info.truth->left})
				h->centre = cv::Point2d((h->centre.x + 0.5) * kx - 0.5,
							(h->centre.y + 0.5) * ky - 0.5);
			cv::Rect &f = info.truth->face;
			f = cv::Rect(cvRound(f.x * kx), cvRound(f.y * ky), cvRound(f.width * kx),
				     cvRound(f.height * ky));
		}
		return true;
	}
	bool can_wait() const override { return inner_->can_wait(); }
	bool lost() const override { return inner_->lost(); }
	std::string lost_reason() const override { return inner_->lost_reason(); }
	std::string end_error() const override { return inner_->end_error(); }
	bool replays_recording() const override { return inner_->replays_recording(); }
	bool rewind() override { return inner_->rewind(); }
	void interrupt() override { inner_->interrupt(); }
	SourceCounters counters() const override { return inner_->counters(); }
	std::string describe() const override
	{
		return inner_->describe() + " at " + std::to_string(size_.width) + "x" +
		       std::to_string(size_.height);
	}
	double fps() const override { return inner_->fps(); }
	cv::Size size() const override { return size_; }
	long frame_count() const override { return inner_->frame_count(); }

private:
	std::unique_ptr<FrameSource> inner_;
	cv::Size size_;
	cv::Mat scratch_;
};

} // namespace

std::unique_ptr<FrameSource> resized_source(std::unique_ptr<FrameSource> source, cv::Size size)
{
	if (!source || size.empty() || source->size() == size)
		return source;
	return std::make_unique<ResizedSource>(std::move(source), size);
}

std::unique_ptr<FrameSource> open_source(std::string_view uri, std::string *error,
					 const SourceHints &hints)
{
	const auto colon = uri.find(':');
	const std::string_view scheme = uri.substr(0, colon);
	const std::string_view rest = colon == std::string_view::npos ? "" : uri.substr(colon + 1);
	if (scheme == "file")
		return open_file_source(std::string(rest), error);
	if (scheme == "synthetic") {
		const std::string_view scene = rest.empty() ? std::string_view("basic") : rest;
		if (!SyntheticScene::exists(scene, error))
			return nullptr;
		return std::make_unique<SyntheticSource>(scene);
	}
	if (scheme == "replay")
		return open_replay_source(std::string(rest), error);
	if (scheme == "v4l2")
		return open_v4l2_source(rest, hints, error);
	if (scheme == "libcamera")
		return open_libcamera_source(rest, hints, error);
	if (error)
		*error = "unknown source '" + std::string(uri) +
			 "' (expected file:PATH, synthetic[:SCENE], replay:PATH, "
			 "v4l2:/dev/videoN or libcamera:ID)";
	return nullptr;
}

std::string first_camera_uri()
{
	std::string uri = first_v4l2_uri();
	return uri.empty() ? first_libcamera_uri() : uri;
}

} // namespace handtrack
