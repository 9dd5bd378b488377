#include "libcamera_source.hpp"

#include "pixel_convert.hpp"
#include "v4l2_source.hpp"

#include <libcamera/libcamera.h>

#include <linux/videodev2.h>
#include <sys/mman.h>

#include <algorithm>
#include <atomic>
#include <charconv>
#include <chrono>
#include <condition_variable>
#include <cstdlib>
#include <deque>
#include <map>
#include <mutex>

namespace handtrack
{

namespace lc = libcamera;

std::uint32_t v4l2_fourcc_for_drm(std::uint32_t drm_fourcc)
{
	// DRM fourccs are built as V4L2's are, from four characters.
	switch (drm_fourcc) {
	case v4l2_fourcc('Y', 'U', 'Y', 'V'):
		return V4L2_PIX_FMT_YUYV;
	case v4l2_fourcc('N', 'V', '1', '2'):
		return V4L2_PIX_FMT_NV12;
	case v4l2_fourcc('M', 'J', 'P', 'G'):
		return V4L2_PIX_FMT_MJPEG;
	case v4l2_fourcc('R', '8', ' ', ' '):
		return V4L2_PIX_FMT_GREY;
	case v4l2_fourcc('R', 'G', '2', '4'): // DRM RGB888: B, G, R in memory
		return V4L2_PIX_FMT_BGR24;
	case v4l2_fourcc('B', 'G', '2', '4'): // DRM BGR888: R, G, B in memory
		return V4L2_PIX_FMT_RGB24;
	default:
		return 0;
	}
}

V4l2DeviceInfo negotiation_view(const std::string &id, const std::vector<LibcameraFormat> &formats)
{
	V4l2DeviceInfo info;
	info.path = id;
	info.capture = info.streaming = true;
	for (const LibcameraFormat &f : formats) {
		const std::uint32_t fourcc = v4l2_fourcc_for_drm(f.drm_fourcc);
		if (fourcc == 0)
			continue;
		V4l2FormatInfo v;
		v.fourcc = fourcc;
		for (cv::Size s : f.sizes)
			v.sizes.push_back(V4l2SizeInfo{s, {}});
		info.formats.push_back(std::move(v));
	}
	return info;
}

int select_camera(const std::vector<std::string> &ids, std::string_view text, std::string *error)
{
	for (std::size_t i = 0; i < ids.size(); ++i)
		if (ids[i] == text)
			return int(i);
	int index = -1;
	const auto r = std::from_chars(text.data(), text.data() + text.size(), index);
	if (r.ec == std::errc() && r.ptr == text.data() + text.size() && index >= 0 &&
	    std::size_t(index) < ids.size())
		return index;
	if (error) {
		std::string known;
		for (std::size_t i = 0; i < ids.size(); ++i)
			known += (known.empty() ? "" : ", ") + std::to_string(i) + " = " + ids[i];
		*error = "libcamera:" + std::string(text) + ": no such camera (" +
			 (ids.empty() ? std::string("libcamera finds none") : known) + ")";
	}
	return -1;
}

namespace
{

std::unique_ptr<lc::CameraManager> started_manager()
{
	// libcamera logs at INFO to stderr by default; only its errors matter to a daemon's log.
	// Its logger reads the variable once, when the first manager is made, and that happens
	// on the main thread before any other starts (device listing, the first open).
	static const bool quiet = [] {
		return ::setenv("LIBCAMERA_LOG_LEVELS", "*:ERROR", 0) == 0;
	}();
	(void)quiet;
	auto manager = std::make_unique<lc::CameraManager>();
	if (manager->start() != 0)
		return nullptr;
	return manager;
}

std::vector<LibcameraFormat> formats_of(const lc::StreamFormats &formats)
{
	std::vector<LibcameraFormat> out;
	for (const lc::PixelFormat &p : formats.pixelformats()) {
		LibcameraFormat f;
		f.drm_fourcc = p.fourcc();
		for (const lc::Size &s : formats.sizes(p))
			f.sizes.emplace_back(int(s.width), int(s.height));
		out.push_back(std::move(f));
	}
	return out;
}

class LibcameraSource final : public FrameSource
{
public:
	~LibcameraSource() override { shutdown(); }

	bool start(const std::string &text, const V4l2Uri &uri, std::string *error)
	{
		manager_ = started_manager();
		if (!manager_)
			return fail("libcamera's camera manager does not start", error);
		std::vector<std::string> ids;
		for (const auto &c : manager_->cameras())
			ids.push_back(c->id());
		const int index = select_camera(ids, uri.path, error);
		if (index < 0)
			return false;
		camera_ = manager_->cameras()[std::size_t(index)];
		id_ = camera_->id();
		name_ = text;
		if (camera_->acquire() != 0)
			return fail(id_ + ": device busy (another program holds the camera)",
				    error);
		acquired_ = true;

		config_ = camera_->generateConfiguration({lc::StreamRole::VideoRecording});
		if (!config_ || config_->empty())
			return fail(id_ + ": no configuration for video recording", error);
		lc::StreamConfiguration &sc = config_->at(0);
		V4l2Choice choice;
		std::string why;
		if (!choose_format(negotiation_view(id_, formats_of(sc.formats())), uri.request,
				   choice, &why))
			return fail(why, error);
		for (const lc::PixelFormat &p : sc.formats().pixelformats())
			if (v4l2_fourcc_for_drm(p.fourcc()) == choice.fourcc)
				sc.pixelFormat = p;
		sc.size = lc::Size(unsigned(choice.size.width), unsigned(choice.size.height));
		sc.bufferCount = unsigned(std::max(2, uri.request.buffers));
		if (config_->validate() == lc::CameraConfiguration::Invalid)
			return fail(id_ + ": libcamera rejects " + sc.toString(), error);
		// Adjusted is fine: what validate left is what the camera will deliver.
		fourcc_ = v4l2_fourcc_for_drm(sc.pixelFormat.fourcc());
		size_ = {int(sc.size.width), int(sc.size.height)};
		if (camera_->configure(config_.get()) != 0)
			return fail(id_ + ": cannot configure " + sc.toString(), error);
		if (!converter_.configure(fourcc_, size_, sc.stride, &why))
			return fail(id_ + ": " + why, error);
		stream_ = sc.stream();

		allocator_ = std::make_unique<lc::FrameBufferAllocator>(camera_);
		if (allocator_->allocate(stream_) < 2)
			return fail(id_ + ": the allocator gave fewer than 2 buffers", error);
		for (const auto &buffer : allocator_->buffers(stream_)) {
			if (!map_planes(*buffer, &why))
				return fail(id_ + ": " + why, error);
			std::unique_ptr<lc::Request> request =
				camera_->createRequest(requests_.size());
			if (!request || request->addBuffer(stream_, buffer.get()) != 0)
				return fail(id_ + ": cannot make a capture request", error);
			requests_.push_back(std::move(request));
		}
		camera_->requestCompleted.connect(this, &LibcameraSource::completed);
		camera_->disconnected.connect(this, &LibcameraSource::disconnected);
		fps_ = choice.fps > 0.0 ? choice.fps : 30.0;
		lc::ControlList controls;
		const std::int64_t period_us = std::llround(1e6 / fps_);
		controls.set(lc::controls::FrameDurationLimits,
			     lc::Span<const std::int64_t, 2>({period_us, period_us}));
		if (camera_->start(&controls) != 0)
			return fail(id_ + ": cannot start streaming", error);
		started_ = true;
		for (auto &r : requests_)
			if (camera_->queueRequest(r.get()) != 0)
				return fail(id_ + ": cannot queue a request", error);
		timeout_ms_ = uri.timeout_ms > 0 ? uri.timeout_ms
						 : std::max(2000, int(std::lround(5000.0 / fps_)));
		return true;
	}

	bool read(cv::Mat &bgr, FrameInfo &info) override
	{
		lost_ = false;
		using Clock = std::chrono::steady_clock;
		const auto deadline = Clock::now() + std::chrono::milliseconds(timeout_ms_);
		for (;;) {
			lc::Request *request = nullptr;
			{
				std::unique_lock<std::mutex> lock(mutex_);
				if (!wake_.wait_until(lock, deadline, [this] {
					    return !done_.empty() || gone_ || interrupted_;
				    })) {
					lost_ = true;
					reason_ = id_ + ": no frame for " +
						  std::to_string(timeout_ms_) + " ms";
					return false;
				}
				if (interrupted_)
					return false;
				if (gone_) {
					lost_ = true;
					reason_ = id_ + ": the camera was disconnected";
					return false;
				}
				// Latest frame: older completed requests go straight back. They are
				// not counted here: they leave a gap in the sequence of the frames
				// taken, which take() counts, as the V4L2 source counts the frames
				// its driver skipped.
				while (done_.size() > 1) {
					requeue(done_.front());
					done_.pop_front();
				}
				request = done_.front();
				done_.pop_front();
			}
			const bool ok = take(request, bgr, info);
			requeue(request);
			if (ok)
				return true;
			counts_.corrupt.fetch_add(1, std::memory_order_relaxed);
		}
	}

	bool can_wait() const override { return false; }
	bool lost() const override { return lost_; }
	std::string lost_reason() const override { return reason_; }
	void interrupt() override
	{
		{
			std::lock_guard<std::mutex> lock(mutex_);
			interrupted_ = true;
		}
		wake_.notify_all();
	}
	SourceCounters counters() const override { return counts_.snapshot(); }
	std::string describe() const override
	{
		return "libcamera:" + id_ + " (" + fourcc_to_string(fourcc_) + ", " +
		       std::to_string(requests_.size()) + " buffers)";
	}
	double fps() const override { return fps_; }
	cv::Size size() const override { return size_; }
	long frame_count() const override { return -1; }

private:
	bool fail(const std::string &why, std::string *error)
	{
		if (error)
			*error = why;
		return false;
	}

	// Maps each dmabuf once, whole, and records where each plane starts in it.
	bool map_planes(const lc::FrameBuffer &buffer, std::string *why)
	{
		std::map<int, std::size_t> extent;
		for (const lc::FrameBuffer::Plane &p : buffer.planes())
			extent[p.fd.get()] =
				std::max(extent[p.fd.get()], std::size_t(p.offset) + p.length);
		std::map<int, std::uint8_t *> base;
		for (const auto &[fd, length] : extent) {
			void *a = ::mmap(nullptr, length, PROT_READ, MAP_SHARED, fd, 0);
			if (a == MAP_FAILED) {
				*why = "cannot map a frame buffer";
				return false;
			}
			maps_.push_back({a, length});
			base[fd] = static_cast<std::uint8_t *>(a);
		}
		const auto &planes = buffer.planes();
		Mapped m;
		m.data = base[planes[0].fd.get()] + planes[0].offset;
		m.length = planes[0].length;
		// The converter reads the planes of NV12 as one block: the chroma must follow the
		// luma directly, as it does in the buffers the V4L2 pipelines allocate.
		for (std::size_t i = 1; i < planes.size(); ++i) {
			const std::uint8_t *next = base[planes[i].fd.get()] + planes[i].offset;
			if (next != m.data + m.length) {
				*why = "the frame's planes are not contiguous in memory";
				return false;
			}
			m.length += planes[i].length;
		}
		mapped_[&buffer] = m;
		return true;
	}

	bool take(lc::Request *request, cv::Mat &bgr, FrameInfo &info)
	{
		if (request->status() != lc::Request::RequestComplete)
			return false;
		const lc::FrameBuffer *buffer = request->findBuffer(stream_);
		if (buffer == nullptr)
			return false;
		// Before the checks below, so that a bad frame is counted as corrupt only, not
		// also as a gap before the next good one.
		const unsigned sequence = buffer->metadata().sequence;
		if (have_sequence_ && sequence > last_sequence_ + 1)
			counts_.camera_dropped.fetch_add(sequence - last_sequence_ - 1,
							 std::memory_order_relaxed);
		have_sequence_ = true;
		last_sequence_ = sequence;
		const auto it = mapped_.find(buffer);
		if (it == mapped_.end() ||
		    buffer->metadata().status != lc::FrameMetadata::FrameSuccess)
			return false;
		std::size_t used = 0;
		for (const auto &p : buffer->metadata().planes())
			used += p.bytesused;
		if (!converter_.convert(it->second.data, std::min(used, it->second.length), bgr,
					&reason_))
			return false;
		const auto sensor = request->metadata().get(lc::controls::SensorTimestamp);
		const std::int64_t t =
			sensor ? *sensor : std::int64_t(buffer->metadata().timestamp);
		info.device_timestamp = t > 0;
		info.timestamp_ns =
			t > 0 ? t
			      : std::chrono::duration_cast<std::chrono::nanoseconds>(
					std::chrono::steady_clock::now().time_since_epoch())
					.count();
		if (t <= 0)
			counts_.host_timestamps.fetch_add(1, std::memory_order_relaxed);
		info.sequence = sequence;
		info.truth.reset();
		return true;
	}

	void requeue(lc::Request *request)
	{
		request->reuse(lc::Request::ReuseBuffers);
		if (started_)
			camera_->queueRequest(request);
	}

	// libcamera's thread: never blocks beyond the queue's lock.
	void completed(lc::Request *request)
	{
		if (request->status() == lc::Request::RequestCancelled)
			return;
		{
			std::lock_guard<std::mutex> lock(mutex_);
			done_.push_back(request);
		}
		wake_.notify_one();
	}
	void disconnected()
	{
		{
			std::lock_guard<std::mutex> lock(mutex_);
			gone_ = true;
		}
		wake_.notify_all();
	}

	void shutdown()
	{
		if (started_) {
			started_ = false;
			camera_->stop();
		}
		if (camera_) {
			camera_->requestCompleted.disconnect(this);
			camera_->disconnected.disconnect(this);
		}
		requests_.clear();
		for (const auto &m : maps_)
			::munmap(m.first, m.second);
		maps_.clear();
		allocator_.reset();
		if (acquired_)
			camera_->release();
		camera_.reset();
		manager_.reset();
	}

	struct Mapped {
		const std::uint8_t *data = nullptr;
		std::size_t length = 0;
	};

	std::unique_ptr<lc::CameraManager> manager_;
	std::shared_ptr<lc::Camera> camera_;
	std::unique_ptr<lc::CameraConfiguration> config_;
	std::unique_ptr<lc::FrameBufferAllocator> allocator_;
	lc::Stream *stream_ = nullptr;
	std::vector<std::unique_ptr<lc::Request>> requests_;
	std::vector<std::pair<void *, std::size_t>> maps_;
	std::map<const lc::FrameBuffer *, Mapped> mapped_;
	PixelConverter converter_;
	std::string id_, name_;
	std::uint32_t fourcc_ = 0;
	cv::Size size_;
	double fps_ = 30.0;
	int timeout_ms_ = 2000;
	bool acquired_ = false, started_ = false;

	std::mutex mutex_;
	std::condition_variable wake_;
	std::deque<lc::Request *> done_; // guarded by mutex_, as are the two flags
	bool gone_ = false, interrupted_ = false;

	bool lost_ = false;
	std::string reason_;
	bool have_sequence_ = false;
	unsigned last_sequence_ = 0;
	SharedSourceCounters counts_;
};

} // namespace

std::unique_ptr<FrameSource> open_libcamera_source(std::string_view text, const SourceHints &hints,
						   std::string *error)
{
	V4l2Uri uri;
	// The same options as v4l2:, with a camera id or index in place of the device path.
	if (!parse_camera_uri(text, hints, uri, error))
		return nullptr;
	auto source = std::make_unique<LibcameraSource>();
	if (!source->start(std::string(text), uri, error))
		return nullptr;
	return source;
}

std::vector<std::string> list_libcamera_cameras()
{
	std::vector<std::string> lines;
	auto manager = started_manager();
	if (!manager)
		return lines;
	for (const auto &camera : manager->cameras()) {
		std::string line = camera->id() + ":";
		auto config = camera->generateConfiguration({lc::StreamRole::VideoRecording});
		if (config && !config->empty())
			for (const lc::PixelFormat &p : config->at(0).formats().pixelformats()) {
				const auto sizes = config->at(0).formats().sizes(p);
				line.append(" ").append(p.toString());
				if (!sizes.empty())
					line.append(" ")
						.append(sizes.front().toString())
						.append("..")
						.append(sizes.back().toString());
				if (v4l2_fourcc_for_drm(p.fourcc()) == 0)
					line += " (not converted)";
				line += ";";
			}
		lines.push_back(line);
	}
	return lines;
}

std::string first_libcamera_uri()
{
	auto manager = started_manager();
	if (!manager || manager->cameras().empty())
		return {};
	return "libcamera:" + manager->cameras().front()->id();
}

} // namespace handtrack
