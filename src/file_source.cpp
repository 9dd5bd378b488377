#include "handtrack/file_source.hpp"

#include <opencv2/videoio.hpp>

#include <chrono>
#include <filesystem>

namespace handtrack
{

namespace
{

class FileSource : public FrameSource
{
public:
	bool open(const std::string &path, std::string *error)
	{
		path_ = path;
		if (!std::filesystem::exists(path)) {
			if (error)
				*error = "file source: no such file '" + path + "'";
			return false;
		}
		if (!cap_.open(path) || !cap_.isOpened()) {
			if (error)
				*error = "file source: OpenCV cannot decode '" + path + "'";
			return false;
		}
		fps_ = cap_.get(cv::CAP_PROP_FPS);
		if (!(fps_ > 0.0))
			fps_ = 30.0;
		size_ = {int(cap_.get(cv::CAP_PROP_FRAME_WIDTH)),
			 int(cap_.get(cv::CAP_PROP_FRAME_HEIGHT))};
		count_ = long(cap_.get(cv::CAP_PROP_FRAME_COUNT));
		return true;
	}
	bool read(cv::Mat &bgr, FrameInfo &info) override
	{
		if (!cap_.read(bgr) || bgr.empty())
			return false;
		info.sequence = seq_++;
		info.timestamp_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
					    std::chrono::steady_clock::now().time_since_epoch())
					    .count();
		info.truth.reset();
		return true;
	}
	std::string describe() const override { return "file:" + path_; }
	double fps() const override { return fps_; }
	cv::Size size() const override { return size_; }
	long frame_count() const override { return count_ > 0 ? count_ : -1; }

private:
	std::string path_;
	cv::VideoCapture cap_;
	double fps_ = 30.0;
	cv::Size size_;
	long count_ = -1;
	std::int64_t seq_ = 0;
};

} // namespace

std::unique_ptr<FrameSource> open_file_source(const std::string &path, std::string *error)
{
	auto source = std::make_unique<FileSource>();
	if (!source->open(path, error))
		return nullptr;
	return source;
}

} // namespace handtrack
