#include "v4l2_camera.hpp"

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>

#include <fcntl.h>
#include <linux/videodev2.h>
#include <poll.h>
#include <sys/mman.h>

namespace handtrack
{

namespace
{

// Requests whose interruption by a signal is simply repeated.
int xioctl(V4l2Io &io, int fd, unsigned long request, void *arg)
{
	int r;
	do {
		r = io.ioctl(fd, request, arg);
	} while (r == -1 && errno == EINTR);
	return r;
}

std::string text(const std::uint8_t *s, std::size_t n)
{
	return std::string(reinterpret_cast<const char *>(s),
			   strnlen(reinterpret_cast<const char *>(s), n));
}

double rate_of(const v4l2_fract &interval)
{
	return interval.numerator > 0 ? double(interval.denominator) / double(interval.numerator)
				      : 0.0;
}

void enumerate_rates(V4l2Io &io, int fd, std::uint32_t fourcc, V4l2SizeInfo &size)
{
	for (std::uint32_t i = 0; i < 64; ++i) {
		v4l2_frmivalenum e{};
		e.index = i;
		e.pixel_format = fourcc;
		e.width = std::uint32_t(size.size.width);
		e.height = std::uint32_t(size.size.height);
		if (xioctl(io, fd, VIDIOC_ENUM_FRAMEINTERVALS, &e) == -1)
			return;
		if (e.type == V4L2_FRMIVAL_TYPE_DISCRETE) {
			size.rates.push_back(rate_of(e.discrete));
		} else {
			// A range: its fastest and slowest rates bound what S_PARM may give.
			size.rates.push_back(rate_of(e.stepwise.min));
			size.rates.push_back(rate_of(e.stepwise.max));
			return;
		}
	}
}

void enumerate_sizes(V4l2Io &io, int fd, V4l2FormatInfo &format)
{
	for (std::uint32_t i = 0; i < 256; ++i) {
		v4l2_frmsizeenum e{};
		e.index = i;
		e.pixel_format = format.fourcc;
		if (xioctl(io, fd, VIDIOC_ENUM_FRAMESIZES, &e) == -1)
			break;
		if (e.type == V4L2_FRMSIZE_TYPE_DISCRETE) {
			V4l2SizeInfo s;
			s.size = {int(e.discrete.width), int(e.discrete.height)};
			format.sizes.push_back(s);
		} else {
			format.stepwise = true;
			format.step = {int(std::max(1u, e.stepwise.step_width)),
				       int(std::max(1u, e.stepwise.step_height))};
			V4l2SizeInfo lo, hi;
			lo.size = {int(e.stepwise.min_width), int(e.stepwise.min_height)};
			hi.size = {int(e.stepwise.max_width), int(e.stepwise.max_height)};
			format.sizes = {lo, hi};
			break;
		}
	}
	if (!format.stepwise)
		for (V4l2SizeInfo &s : format.sizes)
			enumerate_rates(io, fd, format.fourcc, s);
}

int preference(std::uint32_t fourcc)
{
	const auto &order = supported_fourccs();
	const auto it = std::find(order.begin(), order.end(), fourcc);
	return it == order.end() ? -1 : int(it - order.begin());
}

// The size a format can give nearest to want.
cv::Size nearest_size(const V4l2FormatInfo &f, cv::Size want)
{
	if (f.stepwise && f.sizes.size() == 2) {
		const cv::Size lo = f.sizes[0].size, hi = f.sizes[1].size;
		const auto snap = [](int v, int min, int max, int step) {
			const int r =
				min + (std::clamp(v, min, max) - min + step / 2) / step * step;
			return r > max ? r - step : r;
		};
		return {snap(want.width, lo.width, hi.width, f.step.width),
			snap(want.height, lo.height, hi.height, f.step.height)};
	}
	if (f.sizes.empty())
		return want; // no size enumeration (some drivers): S_FMT says what it can do
	cv::Size best;
	long best_distance = std::numeric_limits<long>::max();
	for (const V4l2SizeInfo &s : f.sizes) {
		const long d = std::labs(long(s.size.width) - want.width) +
			       std::labs(long(s.size.height) - want.height);
		if (d < best_distance) {
			best_distance = d;
			best = s.size;
		}
	}
	return best;
}

std::string offered(const V4l2DeviceInfo &info)
{
	std::string s;
	for (const V4l2FormatInfo &f : info.formats)
		s += (s.empty() ? "" : ", ") + fourcc_to_string(f.fourcc);
	return s.empty() ? "no formats" : s;
}

} // namespace

std::uint32_t fourcc_from_string(const std::string &s)
{
	if (s.size() != 4)
		return 0;
	for (char c : s)
		if (c < 0x20 || c > 0x7e)
			return 0;
	return v4l2_fourcc(s[0], s[1], s[2], s[3]);
}

std::string fourcc_to_string(std::uint32_t fourcc)
{
	std::string s(4, ' ');
	for (int i = 0; i < 4; ++i)
		s[std::size_t(i)] = char((fourcc >> (8 * i)) & 0xff);
	// Trailing spaces pad short names ("BGR3" has none, "GREY" none, but "Y16 " one).
	while (!s.empty() && s.back() == ' ')
		s.pop_back();
	return s;
}

const std::vector<std::uint32_t> &supported_fourccs()
{
	static const std::vector<std::uint32_t> order = {
		V4L2_PIX_FMT_YUYV, V4L2_PIX_FMT_NV12,  V4L2_PIX_FMT_MJPEG,
		V4L2_PIX_FMT_GREY, V4L2_PIX_FMT_BGR24, V4L2_PIX_FMT_RGB24,
	};
	return order;
}

bool query_device(V4l2Io &io, int fd, const std::string &path, V4l2DeviceInfo &info,
		  std::string *error)
{
	info = V4l2DeviceInfo{};
	info.path = path;
	v4l2_capability cap{};
	if (xioctl(io, fd, VIDIOC_QUERYCAP, &cap) == -1) {
		if (error)
			*error = path +
				 ": not a V4L2 device (VIDIOC_QUERYCAP: " + std::strerror(errno) +
				 ")";
		return false;
	}
	info.driver = text(cap.driver, sizeof cap.driver);
	info.card = text(cap.card, sizeof cap.card);
	info.bus = text(cap.bus_info, sizeof cap.bus_info);
	const std::uint32_t caps =
		(cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
	info.capture = (caps & V4L2_CAP_VIDEO_CAPTURE) != 0;
	info.streaming = (caps & V4L2_CAP_STREAMING) != 0;
	if (!info.capture)
		return true;
	for (std::uint32_t i = 0; i < 128; ++i) {
		v4l2_fmtdesc d{};
		d.index = i;
		d.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
		if (xioctl(io, fd, VIDIOC_ENUM_FMT, &d) == -1)
			break;
		V4l2FormatInfo f;
		f.fourcc = d.pixelformat;
		f.description = text(d.description, sizeof d.description);
		enumerate_sizes(io, fd, f);
		info.formats.push_back(std::move(f));
	}
	return true;
}

bool choose_format(const V4l2DeviceInfo &info, const V4l2Request &request, V4l2Choice &choice,
		   std::string *error)
{
	const cv::Size want = request.size.empty() ? cv::Size(640, 480) : request.size;
	const double want_fps = request.fps > 0.0 ? request.fps : 30.0;
	if (request.fourcc != 0 && preference(request.fourcc) < 0) {
		if (error)
			*error = "format=" + fourcc_to_string(request.fourcc) +
				 ": handtrack converts only YUYV, NV12, MJPG, GREY, BGR3 and RGB3";
		return false;
	}
	const V4l2FormatInfo *best = nullptr;
	cv::Size best_size;
	long best_distance = std::numeric_limits<long>::max();
	for (const V4l2FormatInfo &f : info.formats) {
		if (preference(f.fourcc) < 0 || (request.fourcc != 0 && f.fourcc != request.fourcc))
			continue;
		const cv::Size s = nearest_size(f, want);
		const long d = std::labs(long(s.width) - want.width) +
			       std::labs(long(s.height) - want.height);
		if (d < best_distance || (d == best_distance && best &&
					  preference(f.fourcc) < preference(best->fourcc))) {
			best = &f;
			best_size = s;
			best_distance = d;
		}
	}
	if (best == nullptr) {
		if (error)
			*error = info.path + ": " +
				 (request.fourcc != 0
					  ? "format " + fourcc_to_string(request.fourcc) +
						    " is not offered"
					  : std::string("no format handtrack converts")) +
				 " (the device offers " + offered(info) + ")";
		return false;
	}
	choice.fourcc = best->fourcc;
	choice.size = best_size;
	choice.fps = 0.0;
	for (const V4l2SizeInfo &s : best->sizes)
		if (s.size == best_size)
			for (double r : s.rates)
				if (choice.fps == 0.0 ||
				    std::fabs(r - want_fps) < std::fabs(choice.fps - want_fps))
					choice.fps = r;
	if (choice.fps == 0.0)
		choice.fps = want_fps; // nothing listed: ask S_PARM for the request
	return true;
}

V4l2Camera::~V4l2Camera()
{
	stop();
}

bool V4l2Camera::fail(const std::string &what, int err, std::string *error)
{
	std::string cause = std::strerror(err);
	if (err == EBUSY)
		cause = "device busy (another program is using it)";
	else if (err == EACCES || err == EPERM)
		cause = "permission denied (is the user in group video?)";
	else if (err == ENOENT)
		cause = "no such device";
	error_ = info_.path + ": " + what + ": " + cause;
	if (error)
		*error = error_;
	stop();
	return false;
}

V4l2Camera::Next V4l2Camera::lose(const std::string &what, int err)
{
	error_ = info_.path + ": " + what + ": " + std::strerror(err);
	return Next::Lost;
}

bool V4l2Camera::start(const std::string &path, const V4l2Request &request, std::string *error)
{
	stop();
	error_.clear();
	info_ = V4l2DeviceInfo{};
	info_.path = path;
	fd_ = io_.open(path.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
	if (fd_ < 0)
		return fail("cannot open", errno, error);
	std::string why;
	if (!query_device(io_, fd_, path, info_, &why)) {
		error_ = why;
		if (error)
			*error = why;
		stop();
		return false;
	}
	if (!info_.capture || !info_.streaming) {
		error_ = path + ": " + info_.card +
			 (info_.capture ? " has no streaming I/O"
					: " is not a video capture device");
		if (error)
			*error = error_;
		stop();
		return false;
	}
	V4l2Choice choice;
	if (!choose_format(info_, request, choice, &why)) {
		error_ = why;
		if (error)
			*error = why;
		stop();
		return false;
	}

	v4l2_format fmt{};
	fmt.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
	fmt.fmt.pix.width = std::uint32_t(choice.size.width);
	fmt.fmt.pix.height = std::uint32_t(choice.size.height);
	fmt.fmt.pix.pixelformat = choice.fourcc;
	fmt.fmt.pix.field = V4L2_FIELD_NONE;
	if (xioctl(io_, fd_, VIDIOC_S_FMT, &fmt) == -1)
		return fail("VIDIOC_S_FMT " + fourcc_to_string(choice.fourcc), errno, error);
	// The driver may adjust: what it set is what it will deliver.
	fourcc_ = fmt.fmt.pix.pixelformat;
	size_ = {int(fmt.fmt.pix.width), int(fmt.fmt.pix.height)};
	if (preference(fourcc_) < 0)
		return fail("the driver replaced " + fourcc_to_string(choice.fourcc) + " with " +
				    fourcc_to_string(fourcc_) +
				    ", which handtrack does not convert",
			    EINVAL, error);
	if (size_.width <= 0 || size_.height <= 0 || size_.width > 8192 || size_.height > 8192)
		return fail("the driver set an unusable size", EINVAL, error);
	bytes_per_line_ = fmt.fmt.pix.bytesperline;
	image_bytes_ = fmt.fmt.pix.sizeimage;

	v4l2_streamparm parm{};
	parm.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
	if (xioctl(io_, fd_, VIDIOC_G_PARM, &parm) == 0 &&
	    (parm.parm.capture.capability & V4L2_CAP_TIMEPERFRAME)) {
		parm.parm.capture.timeperframe = {1000,
						  std::uint32_t(std::lround(choice.fps * 1000))};
		if (xioctl(io_, fd_, VIDIOC_S_PARM, &parm) == -1)
			return fail("VIDIOC_S_PARM", errno, error);
	}
	fps_ = rate_of(parm.parm.capture.timeperframe);
	if (!(fps_ > 0.0))
		fps_ = choice.fps;

	v4l2_requestbuffers req{};
	req.count = std::uint32_t(std::max(1, request.buffers));
	req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
	req.memory = V4L2_MEMORY_MMAP;
	if (xioctl(io_, fd_, VIDIOC_REQBUFS, &req) == -1)
		return fail("VIDIOC_REQBUFS", errno, error);
	if (req.count < 2) {
		error_ = path + ": the driver granted " + std::to_string(req.count) +
			 " buffer(s) of the " + std::to_string(request.buffers) +
			 " asked for; streaming needs at least 2";
		if (error)
			*error = error_;
		stop();
		return false;
	}
	buffers_.resize(req.count);
	for (std::uint32_t i = 0; i < req.count; ++i) {
		v4l2_buffer b{};
		b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
		b.memory = V4L2_MEMORY_MMAP;
		b.index = i;
		if (xioctl(io_, fd_, VIDIOC_QUERYBUF, &b) == -1)
			return fail("VIDIOC_QUERYBUF", errno, error);
		void *address = io_.mmap(b.length, fd_, off_t(b.m.offset));
		if (address == MAP_FAILED)
			return fail("mmap of buffer " + std::to_string(i), errno, error);
		buffers_[i] = {address, b.length};
		if (xioctl(io_, fd_, VIDIOC_QBUF, &b) == -1)
			return fail("VIDIOC_QBUF", errno, error);
	}
	int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
	if (xioctl(io_, fd_, VIDIOC_STREAMON, &type) == -1)
		return fail("VIDIOC_STREAMON", errno, error);
	streaming_ = true;
	have_sequence_ = false;
	interrupted_.store(false, std::memory_order_relaxed);
	return true;
}

void V4l2Camera::stop()
{
	if (fd_ < 0)
		return;
	if (streaming_) {
		int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
		xioctl(io_, fd_, VIDIOC_STREAMOFF, &type);
		streaming_ = false;
	}
	for (const Buffer &b : buffers_)
		if (b.address != nullptr)
			io_.munmap(b.address, b.length);
	if (!buffers_.empty()) {
		v4l2_requestbuffers req{};
		req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
		req.memory = V4L2_MEMORY_MMAP;
		xioctl(io_, fd_, VIDIOC_REQBUFS, &req); // count 0 frees them
	}
	buffers_.clear();
	io_.close(fd_);
	fd_ = -1;
}

V4l2Camera::Next V4l2Camera::next(V4l2Frame &frame, int timeout_ms)
{
	using Clock = std::chrono::steady_clock;
	if (!streaming_)
		return Next::Lost;
	// Short slices so interrupt() is seen quickly without a second descriptor to poll.
	constexpr int kSliceMs = 50;
	const auto deadline = Clock::now() + std::chrono::milliseconds(timeout_ms);
	for (;;) {
		if (interrupted_.load(std::memory_order_relaxed))
			return Next::Stopped;
		const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
					  deadline - Clock::now())
					  .count();
		if (left <= 0)
			return Next::Timeout;
		short revents = 0;
		const int n = io_.poll(fd_, POLLIN, int(std::min<long>(left, kSliceMs)), &revents);
		if (n == -1) {
			if (errno == EINTR)
				continue;
			return lose("poll", errno);
		}
		if (n == 0)
			continue;
		if (revents & (POLLERR | POLLHUP | POLLNVAL)) {
			if (!(revents & POLLIN))
				return lose("the device stopped streaming (poll)", ENODEV);
		}
		v4l2_buffer b{};
		b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
		b.memory = V4L2_MEMORY_MMAP;
		if (io_.ioctl(fd_, VIDIOC_DQBUF, &b) == -1) {
			if (errno == EAGAIN || errno == EINTR)
				continue; // woken without a buffer ready
			return lose("VIDIOC_DQBUF", errno);
		}
		if (b.index >= buffers_.size())
			return lose("VIDIOC_DQBUF gave an unknown buffer", EIO);
		if (have_sequence_ && b.sequence > last_sequence_ + 1)
			camera_dropped_ += std::int64_t(b.sequence - last_sequence_ - 1);
		have_sequence_ = true;
		last_sequence_ = b.sequence;
		if (b.flags & V4L2_BUF_FLAG_ERROR) {
			++corrupt_;
			if (xioctl(io_, fd_, VIDIOC_QBUF, &b) == -1)
				return lose("VIDIOC_QBUF", errno);
			return Next::Corrupt;
		}
		frame.data = static_cast<const std::uint8_t *>(buffers_[b.index].address);
		frame.bytes = std::min<std::size_t>(b.bytesused, buffers_[b.index].length);
		frame.index = b.index;
		frame.sequence = b.sequence;
		const bool monotonic = (b.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK) ==
				       V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC;
		frame.driver_timestamp =
			monotonic && (b.timestamp.tv_sec != 0 || b.timestamp.tv_usec != 0);
		frame.timestamp_ns = frame.driver_timestamp
					     ? std::int64_t(b.timestamp.tv_sec) * 1000000000 +
						       std::int64_t(b.timestamp.tv_usec) * 1000
					     : std::chrono::duration_cast<std::chrono::nanoseconds>(
						       Clock::now().time_since_epoch())
						       .count();
		return Next::Frame;
	}
}

bool V4l2Camera::release(const V4l2Frame &frame)
{
	v4l2_buffer b{};
	b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
	b.memory = V4L2_MEMORY_MMAP;
	b.index = frame.index;
	if (xioctl(io_, fd_, VIDIOC_QBUF, &b) == -1) {
		lose("VIDIOC_QBUF", errno);
		streaming_ = false;
		return false;
	}
	return true;
}

std::vector<V4l2DeviceInfo> list_v4l2_devices(V4l2Io &io)
{
	std::vector<std::pair<int, std::string>> nodes;
	std::error_code ec;
	for (const auto &entry : std::filesystem::directory_iterator("/dev", ec)) {
		const std::string name = entry.path().filename().string();
		if (name.rfind("video", 0) != 0 || name.size() == 5)
			continue;
		const std::string digits = name.substr(5);
		if (digits.find_first_not_of("0123456789") != std::string::npos)
			continue;
		nodes.emplace_back(std::stoi(digits), entry.path().string());
	}
	std::sort(nodes.begin(), nodes.end());
	std::vector<V4l2DeviceInfo> devices;
	for (const auto &[number, path] : nodes) {
		const int fd = io.open(path.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
		if (fd < 0)
			continue;
		V4l2DeviceInfo info;
		if (query_device(io, fd, path, info, nullptr) && info.capture)
			devices.push_back(std::move(info));
		io.close(fd);
	}
	return devices;
}

} // namespace handtrack
