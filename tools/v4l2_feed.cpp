// handtrack_v4l2_feed: writes the frames of a clip into a V4L2 output device (v4l2loopback), so
// that a V4L2 reader such as `handtrackd --source v4l2:/dev/videoN` receives known frames
// through a real kernel driver. scripts/vm-test runs it inside the test VM.
//
//   handtrack_v4l2_feed --clip CLIP --device /dev/videoN [--format BGR3|YUYV] [--fps F]
//                       [--loop] [--frames N] [--lockstep SOCKET [--reports FILE]]
//
// --lockstep paces by the daemon instead of a clock: frame k+1 is written only once the report
// of frame k has arrived, so a slow (emulated) tracker never drops a frame and the reports
// match the clip's frames one to one, as a `file:` run of the same clip does.
#include "unix_socket.hpp"
#include "v4l2_camera.hpp"

#include <CLI/CLI.hpp>
#include <linux/videodev2.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fcntl.h>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>
#include <sys/ioctl.h>
#include <thread>
#include <unistd.h>
#include <vector>

using namespace handtrack;
using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

namespace
{

constexpr const char *kName = "handtrack_v4l2_feed";
constexpr int kExitOk = 0;
constexpr int kExitFailed = 1;
constexpr int kExitUsage = 2;

// Thrown for any failure: main prints the one line and exits non-zero.
struct Failure {
	std::string message;
};

[[noreturn]] void fail(const std::string &message)
{
	throw Failure{message};
}

std::string errno_text()
{
	return std::strerror(errno);
}

int xioctl(int fd, unsigned long request, void *arg)
{
	int r;
	do
		r = ::ioctl(fd, request, arg);
	while (r < 0 && errno == EINTR);
	return r;
}

// BT.601 with video range, the inverse of what readers (OpenCV's COLOR_YUV2BGR_YUYV, most
// drivers) assume for YUYV; each pair of pixels shares the mean of their chroma.
void bgr_to_yuyv(const cv::Mat &bgr, std::vector<std::uint8_t> &out)
{
	const int w = bgr.cols, h = bgr.rows;
	out.resize(std::size_t(w) * std::size_t(h) * 2);
	auto clamp8 = [](double v) {
		return std::uint8_t(v < 0 ? 0 : v > 255 ? 255 : std::lround(v));
	};
	for (int y = 0; y < h; ++y) {
		const std::uint8_t *p = bgr.ptr<std::uint8_t>(y);
		std::uint8_t *o = out.data() + std::size_t(y) * std::size_t(w) * 2;
		for (int x = 0; x + 1 < w; x += 2, p += 6, o += 4) {
			double u = 0, v = 0;
			for (int i = 0; i < 2; ++i) {
				const double b = p[3 * i], g = p[3 * i + 1], r = p[3 * i + 2];
				o[2 * i] = clamp8(16 + 0.257 * r + 0.504 * g + 0.098 * b);
				u += 128 - 0.148 * r - 0.291 * g + 0.439 * b;
				v += 128 + 0.439 * r - 0.368 * g - 0.071 * b;
			}
			o[1] = clamp8(u / 2);
			o[3] = clamp8(v / 2);
		}
	}
}

// The clip, frame after frame; with loop, from the start again at its end.
class Clip
{
public:
	Clip(const std::string &path, bool loop) : path_(path), loop_(loop)
	{
		open();
		fps_ = capture_.get(cv::CAP_PROP_FPS);
	}

	double fps() const { return fps_; }

	// The next frame, or false at the end of a clip that does not loop.
	bool next(cv::Mat &frame)
	{
		if (capture_.read(frame) && !frame.empty())
			return check(frame);
		if (!loop_)
			return false;
		open();
		if (!capture_.read(frame) || frame.empty())
			fail(path_ + ": no frame after reopening it to loop");
		return check(frame);
	}

private:
	void open()
	{
		// Without this, OpenCV tries every backend on a missing path, slowly and noisily.
		if (!std::filesystem::exists(path_))
			fail(path_ + ": no such file");
		capture_.release();
		if (!capture_.open(path_, cv::CAP_ANY))
			fail(path_ + ": OpenCV cannot open this clip");
	}

	// A device format is fixed once set; a clip that changes size mid-way cannot be fed.
	bool check(const cv::Mat &frame)
	{
		if (frame.type() != CV_8UC3)
			fail(path_ + ": decoded frames are not 8-bit BGR");
		if (size_.empty())
			size_ = frame.size();
		else if (frame.size() != size_)
			fail(path_ + ": frame size changes from " + std::to_string(size_.width) +
			     "x" + std::to_string(size_.height) + " to " +
			     std::to_string(frame.cols) + "x" + std::to_string(frame.rows));
		return true;
	}

	std::string path_;
	bool loop_;
	cv::VideoCapture capture_;
	double fps_ = 0;
	cv::Size size_;
};

// A V4L2 output device fed with write(2): v4l2loopback's simplest producer interface, and the
// one that leaves the device's buffer handling entirely to the driver.
class OutputDevice
{
public:
	OutputDevice(const std::string &path, std::uint32_t fourcc) : path_(path), fourcc_(fourcc)
	{
		fd_ = ::open(path.c_str(), O_RDWR);
		if (fd_ < 0)
			fail(path + ": " + errno_text());
		v4l2_capability cap{};
		if (xioctl(fd_, VIDIOC_QUERYCAP, &cap) < 0)
			fail(path + ": not a V4L2 device (VIDIOC_QUERYCAP: " + errno_text() + ")");
		const std::uint32_t caps = (cap.capabilities & V4L2_CAP_DEVICE_CAPS)
						   ? cap.device_caps
						   : cap.capabilities;
		if (!(caps & V4L2_CAP_VIDEO_OUTPUT))
			fail(path + ": " + reinterpret_cast<const char *>(cap.card) +
			     " is not a video output device (a v4l2loopback device is)");
		if (!(caps & V4L2_CAP_READWRITE))
			fail(path + ": the device takes no write(2)");
	}
	~OutputDevice()
	{
		if (fd_ >= 0)
			::close(fd_);
	}
	OutputDevice(const OutputDevice &) = delete;
	OutputDevice &operator=(const OutputDevice &) = delete;

	void set_format(cv::Size size, double fps)
	{
		v4l2_format f{};
		f.type = V4L2_BUF_TYPE_VIDEO_OUTPUT;
		f.fmt.pix.width = std::uint32_t(size.width);
		f.fmt.pix.height = std::uint32_t(size.height);
		f.fmt.pix.pixelformat = fourcc_;
		f.fmt.pix.field = V4L2_FIELD_NONE;
		const std::uint32_t bpp = fourcc_ == V4L2_PIX_FMT_BGR24 ? 3 : 2;
		f.fmt.pix.bytesperline = f.fmt.pix.width * bpp;
		f.fmt.pix.sizeimage = f.fmt.pix.bytesperline * f.fmt.pix.height;
		f.fmt.pix.colorspace = V4L2_COLORSPACE_SRGB;
		if (xioctl(fd_, VIDIOC_S_FMT, &f) < 0)
			fail(path_ + ": VIDIOC_S_FMT " + fourcc_to_string(fourcc_) + " " +
			     std::to_string(size.width) + "x" + std::to_string(size.height) + ": " +
			     errno_text());
		// A driver may adjust what it cannot do; feeding it anyway would shear every frame.
		if (f.fmt.pix.width != std::uint32_t(size.width) ||
		    f.fmt.pix.height != std::uint32_t(size.height) ||
		    f.fmt.pix.pixelformat != fourcc_)
			fail(path_ + ": the device set " + fourcc_to_string(f.fmt.pix.pixelformat) +
			     " " + std::to_string(f.fmt.pix.width) + "x" +
			     std::to_string(f.fmt.pix.height) + " instead of " +
			     fourcc_to_string(fourcc_) + " " + std::to_string(size.width) + "x" +
			     std::to_string(size.height));
		frame_bytes_ = std::size_t(f.fmt.pix.width) * std::size_t(f.fmt.pix.height) * bpp;
		// v4l2loopback (0.12) counts a producer as gone at close only if it streamed; a
		// write(2)-only one leaves an exclusive_caps device announcing no output, so the
		// next producer could not open it.
		int type = V4L2_BUF_TYPE_VIDEO_OUTPUT;
		if (xioctl(fd_, VIDIOC_STREAMON, &type) < 0)
			fail(path_ + ": VIDIOC_STREAMON (output): " + errno_text());
		// Readers ask the device for its rate (VIDIOC_G_PARM); an unknown rate is no error.
		v4l2_streamparm p{};
		p.type = V4L2_BUF_TYPE_VIDEO_OUTPUT;
		p.parm.output.timeperframe.numerator = 1000;
		p.parm.output.timeperframe.denominator = std::uint32_t(std::lround(fps * 1000));
		xioctl(fd_, VIDIOC_S_PARM, &p);
	}

	void write_frame(const std::uint8_t *data, std::size_t bytes)
	{
		if (bytes != frame_bytes_)
			fail(path_ + ": frame of " + std::to_string(bytes) +
			     " bytes, format wants " + std::to_string(frame_bytes_));
		ssize_t n;
		do
			n = ::write(fd_, data, bytes);
		while (n < 0 && errno == EINTR);
		if (n < 0)
			fail(path_ + ": write: " + errno_text());
		// One write is one frame: a short one would leave the rest in the next frame.
		if (std::size_t(n) != bytes)
			fail(path_ + ": write took " + std::to_string(n) + " of " +
			     std::to_string(bytes) + " bytes");
	}

private:
	std::string path_;
	std::uint32_t fourcc_;
	int fd_ = -1;
	std::size_t frame_bytes_ = 0;
};

// The daemon as seen by a watching client: each HANDS report, in order.
class DaemonWatch
{
public:
	// Waits up to timeout for the socket to answer (the daemon may start after the feeder).
	DaemonWatch(const std::string &path, std::chrono::milliseconds timeout) : path_(path)
	{
		const auto deadline = Clock::now() + timeout;
		std::string error;
		for (;;) {
			fd_ = connect_unix(path, &error);
			if (fd_)
				break;
			if (Clock::now() >= deadline)
				fail("no daemon answers at " + path + " (" + error + ")");
			std::this_thread::sleep_for(50ms);
		}
		reader_.emplace(fd_.get());
		std::string line;
		if (reader_->next(line, std::chrono::duration_cast<std::chrono::milliseconds>(
						deadline - Clock::now() + 5s)) !=
		    LineReader::Status::Line)
			fail(path + ": no VERSION message from the daemon");
		const auto version = nlohmann::json::parse(line, nullptr, false);
		if (version.is_discarded() || version.value("class", "") != "VERSION" ||
		    version.value("proto_major", 0) != 1)
			fail(path + ": expected a protocol 1 VERSION message, got: " +
			     line.substr(0, 200));
		if (!send_all(fd_.get(), "?WATCH={\"enable\":true}\n"))
			fail(path + ": cannot send ?WATCH");
	}

	// The next HANDS report within timeout, or nothing; other classes are skipped.
	std::optional<nlohmann::json> report(std::chrono::milliseconds timeout, std::string &raw)
	{
		const auto deadline = Clock::now() + timeout;
		for (;;) {
			const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
				deadline - Clock::now());
			if (left.count() <= 0)
				return std::nullopt;
			const auto status = reader_->next(raw, left);
			if (status == LineReader::Status::Timeout)
				return std::nullopt;
			if (status != LineReader::Status::Line)
				fail(path_ + ": the daemon closed the connection");
			auto m = nlohmann::json::parse(raw, nullptr, false);
			if (m.is_discarded())
				fail(path_ + ": not JSON: " + raw.substr(0, 200));
			if (m.value("class", "") == "ERROR")
				fail(path_ + ": daemon: " + m.value("message", ""));
			if (m.value("class", "") == "HANDS")
				return m;
		}
	}

private:
	std::string path_;
	UniqueFd fd_;
	std::optional<LineReader> reader_;
};

struct Options {
	std::string clip;
	std::string device;
	std::string format = "BGR3";
	double fps = 0;
	bool loop = false;
	long frames = 0;
	std::string lockstep;
	std::string reports;
	double timeout_s = 60;
	double resend_s = 2;
};

class Feeder
{
public:
	explicit Feeder(const Options &o)
	    : o_(o), clip_(o.clip, o.loop),
	      fourcc_(o.format == "YUYV" ? V4L2_PIX_FMT_YUYV : V4L2_PIX_FMT_BGR24),
	      device_(o.device, fourcc_)
	{
		if (o.fps > 0)
			fps_ = o.fps;
		else if (clip_.fps() > 0 && clip_.fps() < 1000)
			fps_ = clip_.fps();
	}

	int run()
	{
		if (!clip_.next(frame_))
			fail(o_.clip + ": no frame in this clip");
		device_.set_format(frame_.size(), fps_);
		// With exclusive_caps=1, v4l2loopback offers capture only once a producer has
		// written, so the reader can start only after this first frame.
		write_current();
		std::fprintf(stderr, "%s: %s: %s %dx%d, first frame written\n", kName,
			     o_.device.c_str(), o_.format.c_str(), frame_.cols, frame_.rows);
		const long written = o_.lockstep.empty() ? run_paced() : run_lockstep();
		std::fprintf(stderr, "%s: %ld frames written to %s\n", kName, written,
			     o_.device.c_str());
		return kExitOk;
	}

private:
	void write_current()
	{
		if (fourcc_ == V4L2_PIX_FMT_BGR24) {
			// Exactly the bytes OpenCV decoded, so the reader tracks what a file: run
			// of the same clip tracks.
			const cv::Mat packed = frame_.isContinuous() ? frame_ : frame_.clone();
			device_.write_frame(packed.data, packed.total() * packed.elemSize());
		} else {
			bgr_to_yuyv(frame_, wire_);
			device_.write_frame(wire_.data(), wire_.size());
		}
	}

	bool more(long written) const { return o_.frames <= 0 || written < o_.frames; }

	long run_paced()
	{
		const auto period = std::chrono::duration_cast<Clock::duration>(
			std::chrono::duration<double>(1.0 / fps_));
		auto due = Clock::now();
		long written = 1;
		while (more(written) && clip_.next(frame_)) {
			due += period;
			std::this_thread::sleep_until(due);
			write_current();
			++written;
		}
		return written;
	}

	std::chrono::milliseconds seconds(double s) const
	{
		return std::chrono::milliseconds(std::lround(s * 1000));
	}

	long run_lockstep()
	{
		DaemonWatch daemon(o_.lockstep, seconds(o_.timeout_s));
		std::ofstream reports;
		if (!o_.reports.empty()) {
			reports.open(o_.reports);
			if (!reports)
				fail(o_.reports + ": cannot write");
		}
		std::string raw;
		// Start-up: the daemon may have captured the first frame before this client
		// watched (its report is lost to us) or may not be streaming yet (the frame is
		// lost to it), so the first frame is written again, less and less often, until a
		// report comes.
		const auto start_deadline = Clock::now() + seconds(o_.timeout_s);
		auto resend = seconds(o_.resend_s);
		int copies = 1;
		std::optional<nlohmann::json> first;
		while (!(first = daemon.report(resend, raw))) {
			if (Clock::now() >= start_deadline)
				fail("no report from the daemon within " +
				     std::to_string(o_.timeout_s) +
				     " s of writing the first frame " + std::to_string(copies) +
				     " times");
			write_current();
			++copies;
			resend = std::min(resend * 2, seconds(16));
		}
		// Every copy the daemon captured gets a report; the last of them stands for the
		// first frame, and frame 2 may go only when none is left in flight.
		long long last_frame = first->value("frame", -1LL);
		std::string first_raw = raw;
		int reports_of_first = 1;
		if (copies > 1) {
			while (auto more_of_first = daemon.report(resend, raw)) {
				last_frame = more_of_first->value("frame", -1LL);
				first_raw = raw;
				++reports_of_first;
			}
		}
		std::fprintf(
			stderr,
			"%s: lockstep with %s: first frame written %d times, %d reports of it, "
			"daemon frame %lld\n",
			kName, o_.lockstep.c_str(), copies, reports_of_first, last_frame);
		if (reports)
			reports << first_raw << '\n';

		long written = 1;
		while (more(written) && clip_.next(frame_)) {
			write_current();
			++written;
			const auto report = daemon.report(seconds(o_.timeout_s), raw);
			if (!report)
				fail("no report from the daemon within " +
				     std::to_string(o_.timeout_s) + " s of writing frame " +
				     std::to_string(written - 1));
			const long long f = report->value("frame", -1LL);
			if (f <= last_frame)
				fail("report of daemon frame " + std::to_string(f) +
				     " after frame " + std::to_string(last_frame) +
				     ": reports out of order");
			last_frame = f;
			if (reports) {
				reports << raw << '\n';
				reports.flush();
			}
		}
		return written;
	}

	Options o_;
	Clip clip_;
	std::uint32_t fourcc_;
	OutputDevice device_;
	double fps_ = 30;
	cv::Mat frame_;
	std::vector<std::uint8_t> wire_;
};

} // namespace

int main(int argc, char **argv)
{
	CLI::App app{std::string(kName) +
		     ": write a clip's frames into a V4L2 output device (v4l2loopback), paced at "
		     "a frame rate or in lockstep with handtrackd's reports"};
	Options o;
	app.add_option("--clip", o.clip, "The clip to play (any video OpenCV decodes)")->required();
	app.add_option("--device", o.device, "The v4l2loopback device, /dev/videoN")->required();
	app.add_option("--format", o.format,
		       "Pixel format written: BGR3 (the decoded bytes as they are) or YUYV")
		->check(CLI::IsMember({"BGR3", "YUYV"}))
		->capture_default_str();
	app.add_option("--fps", o.fps, "Frames per second (default: the clip's own, else 30)")
		->check(CLI::PositiveNumber);
	app.add_flag("--loop", o.loop, "Start the clip again at its end");
	app.add_option("--frames", o.frames, "Stop after writing N frames")
		->check(CLI::PositiveNumber);
	app.add_option("--lockstep", o.lockstep,
		       "Watch the daemon at this socket and write each frame only after the "
		       "report of the one before (--fps is then ignored)");
	app.add_option("--reports", o.reports,
		       "With --lockstep: write the report of each frame to FILE, one line per "
		       "frame in clip order");
	app.add_option("--timeout", o.timeout_s,
		       "With --lockstep: seconds to wait for the daemon and for each report")
		->check(CLI::PositiveNumber)
		->capture_default_str();
	app.add_option("--resend", o.resend_s,
		       "With --lockstep: seconds before the first frame is written again while "
		       "no report has come (doubling each time)")
		->check(CLI::PositiveNumber)
		->capture_default_str();
	app.footer("Exit status: 0 done, 1 failed (one line on stderr says why), 2 a bad option.");
	try {
		app.parse(argc, argv);
	} catch (const CLI::ParseError &e) {
		const int code = app.exit(e);
		return code == 0 ? kExitOk : kExitUsage;
	}
	if (!o.reports.empty() && o.lockstep.empty()) {
		std::fprintf(stderr, "%s: --reports needs --lockstep\n", kName);
		return kExitUsage;
	}
	// A daemon that goes away must surface as an error line, not as a silent SIGPIPE.
	std::signal(SIGPIPE, SIG_IGN);
	try {
		Feeder feeder(o);
		return feeder.run();
	} catch (const Failure &f) {
		std::fprintf(stderr, "%s: %s\n", kName, f.message.c_str());
		return kExitFailed;
	} catch (const cv::Exception &e) {
		std::fprintf(stderr, "%s: OpenCV: %s\n", kName, e.what());
		return kExitFailed;
	}
}
