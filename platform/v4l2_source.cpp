#include "v4l2_source.hpp"

#include "pixel_convert.hpp"

#include <algorithm>
#include <atomic>
#include <charconv>
#include <cmath>

namespace handtrack
{

namespace
{

bool parse_int(std::string_view s, int &out)
{
	const auto r = std::from_chars(s.data(), s.data() + s.size(), out);
	return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

bool parse_size(std::string_view s, cv::Size &out)
{
	const auto x = s.find('x');
	int w = 0, h = 0;
	if (x == std::string_view::npos || !parse_int(s.substr(0, x), w) ||
	    !parse_int(s.substr(x + 1), h) || w <= 0 || h <= 0 || w > 8192 || h > 8192)
		return false;
	out = {w, h};
	return true;
}

class V4l2Source final : public FrameSource
{
public:
	V4l2Source(V4l2Io &io, V4l2Uri uri) : camera_(io), uri_(std::move(uri)) {}

	bool start(std::string *error)
	{
		if (!camera_.start(uri_.path, uri_.request, error))
			return false;
		if (!converter_.configure(camera_.fourcc(), camera_.size(),
					  camera_.bytes_per_line(), error)) {
			*error = uri_.path + ": " + *error;
			return false;
		}
		const double fps = camera_.fps() > 0.0 ? camera_.fps() : 30.0;
		timeout_ms_ = uri_.timeout_ms > 0 ? uri_.timeout_ms
						  : std::max(2000, int(std::lround(5000.0 / fps)));
		return true;
	}

	bool read(cv::Mat &bgr, FrameInfo &info) override
	{
		lost_ = false;
		for (;;) {
			V4l2Frame frame;
			switch (camera_.next(frame, timeout_ms_)) {
			case V4l2Camera::Next::Frame: {
				const bool converted =
					converter_.convert(frame.data, frame.bytes, bgr, &reason_);
				const bool requeued = camera_.release(frame);
				publish_counters(converted ? 0 : 1, frame.driver_timestamp ? 0 : 1);
				if (!converted)
					continue; // corrupt: counted, skipped
				info.sequence = frame.sequence;
				info.timestamp_ns = frame.timestamp_ns;
				info.device_timestamp = frame.driver_timestamp;
				info.truth.reset();
				(void)requeued; // a failed QBUF shows on the next read, as lost
				return true;
			}
			case V4l2Camera::Next::Corrupt:
				publish_counters(0, 0);
				continue;
			case V4l2Camera::Next::Timeout:
				lost_ = true;
				reason_ = uri_.path + ": no frame for " +
					  std::to_string(timeout_ms_) + " ms";
				return false;
			case V4l2Camera::Next::Lost:
				lost_ = true;
				reason_ = camera_.error();
				return false;
			case V4l2Camera::Next::Stopped:
				return false;
			}
		}
	}

	bool can_wait() const override { return false; }
	bool lost() const override { return lost_; }
	std::string lost_reason() const override { return reason_; }
	void interrupt() override { camera_.interrupt(); }
	SourceCounters counters() const override { return counts_.snapshot(); }
	std::string describe() const override
	{
		const V4l2DeviceInfo &d = camera_.device();
		return "v4l2:" + uri_.path + " (" + d.card + ", " +
		       fourcc_to_string(camera_.fourcc()) + ", " +
		       std::to_string(camera_.buffer_count()) + " buffers)";
	}
	double fps() const override { return camera_.fps(); }
	cv::Size size() const override { return camera_.size(); }
	long frame_count() const override { return -1; }

private:
	void publish_counters(int unconverted, int untimed)
	{
		counts_.corrupt.store(camera_.corrupt() + (unconverted_ += unconverted),
				      std::memory_order_relaxed);
		counts_.camera_dropped.store(camera_.camera_dropped(), std::memory_order_relaxed);
		counts_.host_timestamps.fetch_add(untimed, std::memory_order_relaxed);
	}

	V4l2Camera camera_;
	PixelConverter converter_;
	V4l2Uri uri_;
	int timeout_ms_ = 2000;
	bool lost_ = false;
	std::string reason_;
	std::int64_t unconverted_ = 0;
	SharedSourceCounters counts_;
};

} // namespace

bool parse_v4l2_uri(std::string_view text, V4l2Uri &uri, std::string *error)
{
	const auto fail = [&](const std::string &why) {
		if (error)
			*error = why;
		return false;
	};
	const auto q = text.find('?');
	V4l2Uri out;
	out.path = std::string(text.substr(0, q));
	if (out.path.empty())
		return fail("no device path (expected v4l2:/dev/videoN)");
	std::string_view options = q == std::string_view::npos ? "" : text.substr(q + 1);
	while (!options.empty()) {
		const auto amp = options.find('&');
		const std::string_view item = options.substr(0, amp);
		options = amp == std::string_view::npos ? "" : options.substr(amp + 1);
		const auto eq = item.find('=');
		if (eq == std::string_view::npos)
			return fail("option '" + std::string(item) + "' has no value (KEY=VALUE)");
		const std::string_view key = item.substr(0, eq), value = item.substr(eq + 1);
		const std::string named = std::string(key) + "=" + std::string(value);
		int n = 0;
		if (key == "format") {
			std::string upper(value);
			std::transform(upper.begin(), upper.end(), upper.begin(),
				       [](unsigned char c) { return char(std::toupper(c)); });
			if (upper == "MJPEG")
				upper = "MJPG";
			out.request.fourcc = fourcc_from_string(upper);
			const auto &known = supported_fourccs();
			if (std::find(known.begin(), known.end(), out.request.fourcc) ==
			    known.end())
				return fail(named +
					    ": expected YUYV, NV12, MJPG, GREY, BGR3 or RGB3");
		} else if (key == "size") {
			if (!parse_size(value, out.request.size))
				return fail(named + ": expected WIDTHxHEIGHT, each 1 to 8192");
		} else if (key == "fps") {
			if (!parse_int(value, n) || n < 1 || n > 1000)
				return fail(named +
					    ": expected a whole number of frames per second, "
					    "1 to 1000");
			out.request.fps = n;
		} else if (key == "buffers") {
			if (!parse_int(value, n) || n < 2 || n > 32)
				return fail(named + ": expected 2 to 32 buffers");
			out.request.buffers = n;
		} else if (key == "timeout_ms") {
			if (!parse_int(value, n) || n < 100 || n > 600000)
				return fail(named + ": expected 100 to 600000 ms");
			out.timeout_ms = n;
		} else {
			return fail("unknown option '" + std::string(key) +
				    "' (format, size, fps, buffers, timeout_ms)");
		}
	}
	uri = std::move(out);
	return true;
}

bool parse_camera_uri(std::string_view text, const SourceHints &hints, V4l2Uri &uri,
		      std::string *error)
{
	if (!parse_v4l2_uri(text, uri, error))
		return false;
	if (uri.request.size.empty())
		uri.request.size = hints.size;
	if (uri.request.fps == 0.0)
		uri.request.fps = hints.fps;
	if (hints.buffers > 0 && text.find("buffers=") == std::string_view::npos)
		uri.request.buffers = hints.buffers;
	return true;
}

std::unique_ptr<FrameSource> open_v4l2_source(std::string_view text, const SourceHints &hints,
					      std::string *error, V4l2Io &io)
{
	V4l2Uri uri;
	if (!parse_camera_uri(text, hints, uri, error))
		return nullptr;
	auto source = std::make_unique<V4l2Source>(io, std::move(uri));
	std::string why;
	if (!source->start(&why)) {
		if (error)
			*error = why;
		return nullptr;
	}
	return source;
}

std::string first_v4l2_uri(V4l2Io &io)
{
	for (const V4l2DeviceInfo &d : list_v4l2_devices(io)) {
		if (!d.streaming)
			continue;
		V4l2Choice choice;
		if (choose_format(d, V4l2Request{}, choice, nullptr))
			return "v4l2:" + d.path;
	}
	return {};
}

} // namespace handtrack
