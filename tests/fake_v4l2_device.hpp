// A scripted V4L2 capture device behind the V4l2Io interface, for the camera's state machine:
// it answers the enumerations from a table, grants a set number of buffers, and plays a script of
// DQBUF outcomes (a frame, EAGAIN, ENODEV, a buffer flagged bad). It checks the calls' order as a
// driver would (no QBUF of an unknown buffer, no DQBUF before STREAMON) and records what was set.
#pragma once

#include "../platform/v4l2_io.hpp"

#include <opencv2/core.hpp>

#include <cerrno>
#include <cstdint>
#include <cstring>
#include <deque>
#include <functional>
#include <set>
#include <string>
#include <vector>

#include <linux/videodev2.h>
#include <poll.h>
#include <sys/mman.h>

namespace handtrack::testing
{

class FakeV4l2Device final : public V4l2Io
{
public:
	static constexpr int kFd = 42;
	static constexpr const char *kPath = "/dev/fake-video";

	struct Format {
		std::uint32_t fourcc;
		std::vector<cv::Size> sizes;
		std::vector<double> rates; // the same for every size
	};
	struct Event {
		enum Kind { Frame, Again, NoDevice, Flagged };
		Event() = default;
		explicit Event(Kind k) : kind(k) {}
		Kind kind = Frame;
		std::uint32_t sequence = 0;
		bool monotonic = true;
		std::int64_t timestamp_us = 0;
		// Fills the buffer (its bytes, bytesused is set to what it returns); empty: zeros,
		// the whole image.
		std::function<std::size_t(std::uint8_t *, std::size_t)> fill;
	};

	std::vector<Format> formats;
	std::uint32_t granted = 4; // buffers REQBUFS grants at most
	int open_errno = 0;        // e.g. EBUSY
	bool time_per_frame = true;
	std::uint32_t bytes_per_line_padding = 0;
	std::deque<Event> script;

	// Recorded.
	v4l2_pix_format set_format{};
	v4l2_fract set_interval{};
	std::uint32_t requested_buffers = 0;
	int open_count = 0; // open minus close
	bool streaming = false;
	int mapped = 0;
	std::set<std::uint32_t> queued;

	int open(const char *path, int) override
	{
		if (std::string(path) != kPath) {
			errno = ENOENT;
			return -1;
		}
		if (open_errno != 0) {
			errno = open_errno;
			return -1;
		}
		++open_count;
		return kFd;
	}
	int close(int fd) override
	{
		if (fd != kFd)
			return bad(EBADF);
		--open_count;
		return 0;
	}
	void *mmap(std::size_t length, int fd, off_t offset) override
	{
		const std::size_t index = std::size_t(offset) >> 20;
		if (fd != kFd || index >= memory_.size() || length != memory_[index].size()) {
			errno = EINVAL;
			return MAP_FAILED;
		}
		++mapped;
		return memory_[index].data();
	}
	int munmap(void *, std::size_t) override
	{
		--mapped;
		return 0;
	}
	int poll(int fd, short, int, short *revents) override
	{
		if (fd != kFd)
			return bad(EBADF);
		// Nothing scripted: the device has no frame within the timeout.
		*revents = script.empty() ? 0 : POLLIN;
		return script.empty() ? 0 : 1;
	}

	int ioctl(int fd, unsigned long request, void *arg) override
	{
		if (fd != kFd)
			return bad(EBADF);
		switch (request) {
		case VIDIOC_QUERYCAP: {
			auto *c = static_cast<v4l2_capability *>(arg);
			*c = {};
			std::strcpy(reinterpret_cast<char *>(c->driver), "fake");
			std::strcpy(reinterpret_cast<char *>(c->card), "Fake camera");
			std::strcpy(reinterpret_cast<char *>(c->bus_info), "platform:fake");
			c->device_caps = V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_STREAMING;
			c->capabilities = c->device_caps | V4L2_CAP_DEVICE_CAPS;
			return 0;
		}
		case VIDIOC_ENUM_FMT: {
			auto *d = static_cast<v4l2_fmtdesc *>(arg);
			if (d->index >= formats.size())
				return bad(EINVAL);
			d->pixelformat = formats[d->index].fourcc;
			std::strcpy(reinterpret_cast<char *>(d->description), "fake format");
			return 0;
		}
		case VIDIOC_ENUM_FRAMESIZES: {
			auto *e = static_cast<v4l2_frmsizeenum *>(arg);
			const Format *f = find(e->pixel_format);
			if (f == nullptr || e->index >= f->sizes.size())
				return bad(EINVAL);
			e->type = V4L2_FRMSIZE_TYPE_DISCRETE;
			e->discrete = {std::uint32_t(f->sizes[e->index].width),
				       std::uint32_t(f->sizes[e->index].height)};
			return 0;
		}
		case VIDIOC_ENUM_FRAMEINTERVALS: {
			auto *e = static_cast<v4l2_frmivalenum *>(arg);
			const Format *f = find(e->pixel_format);
			if (f == nullptr || e->index >= f->rates.size())
				return bad(EINVAL);
			e->type = V4L2_FRMIVAL_TYPE_DISCRETE;
			e->discrete = {1000, std::uint32_t(f->rates[e->index] * 1000)};
			return 0;
		}
		case VIDIOC_S_FMT: {
			auto &p = static_cast<v4l2_format *>(arg)->fmt.pix;
			if (find(p.pixelformat) == nullptr)
				p.pixelformat = formats.front().fourcc; // as drivers do
			const std::uint32_t bpp = p.pixelformat == V4L2_PIX_FMT_YUYV    ? 2
						  : p.pixelformat == V4L2_PIX_FMT_BGR24 ? 3
						  : p.pixelformat == V4L2_PIX_FMT_RGB24 ? 3
											: 1;
			p.bytesperline = p.width * bpp + bytes_per_line_padding;
			p.sizeimage = p.pixelformat == V4L2_PIX_FMT_NV12
					      ? p.bytesperline * p.height * 3 / 2
				      : p.pixelformat == V4L2_PIX_FMT_MJPEG
					      ? p.width * p.height
					      : p.bytesperline * p.height;
			set_format = p;
			return 0;
		}
		case VIDIOC_G_PARM: {
			auto *s = static_cast<v4l2_streamparm *>(arg);
			s->parm.capture.capability = time_per_frame ? V4L2_CAP_TIMEPERFRAME : 0;
			s->parm.capture.timeperframe = {1, 30};
			return 0;
		}
		case VIDIOC_S_PARM:
			set_interval =
				static_cast<v4l2_streamparm *>(arg)->parm.capture.timeperframe;
			return 0;
		case VIDIOC_REQBUFS: {
			auto *r = static_cast<v4l2_requestbuffers *>(arg);
			if (r->memory != V4L2_MEMORY_MMAP || streaming)
				return bad(EINVAL);
			if (r->count == 0) {
				memory_.clear();
				queued.clear();
				return 0;
			}
			requested_buffers = r->count;
			r->count = std::min(r->count, granted);
			memory_.assign(r->count, std::vector<std::uint8_t>(set_format.sizeimage));
			return 0;
		}
		case VIDIOC_QUERYBUF: {
			auto *b = static_cast<v4l2_buffer *>(arg);
			if (b->index >= memory_.size())
				return bad(EINVAL);
			b->length = std::uint32_t(memory_[b->index].size());
			b->m.offset = b->index << 20;
			return 0;
		}
		case VIDIOC_QBUF: {
			auto *b = static_cast<v4l2_buffer *>(arg);
			if (b->index >= memory_.size() || queued.count(b->index))
				return bad(EINVAL);
			queued.insert(b->index);
			return 0;
		}
		case VIDIOC_STREAMON:
			streaming = true;
			return 0;
		case VIDIOC_STREAMOFF:
			streaming = false;
			return 0;
		case VIDIOC_DQBUF:
			return dequeue(*static_cast<v4l2_buffer *>(arg));
		default:
			return bad(ENOTTY);
		}
	}

private:
	static int bad(int e)
	{
		errno = e;
		return -1;
	}
	const Format *find(std::uint32_t fourcc) const
	{
		for (const Format &f : formats)
			if (f.fourcc == fourcc)
				return &f;
		return nullptr;
	}
	int dequeue(v4l2_buffer &b)
	{
		if (!streaming)
			return bad(EINVAL);
		if (script.empty())
			return bad(EAGAIN);
		Event e = script.front();
		script.pop_front();
		if (e.kind == Event::Again)
			return bad(EAGAIN);
		if (e.kind == Event::NoDevice)
			return bad(ENODEV);
		if (queued.empty())
			return bad(EINVAL); // the camera under test never gave a buffer back
		const std::uint32_t index = *queued.begin();
		queued.erase(queued.begin());
		std::vector<std::uint8_t> &m = memory_[index];
		std::fill(m.begin(), m.end(), 0);
		b.index = index;
		b.bytesused = std::uint32_t(e.fill ? e.fill(m.data(), m.size()) : m.size());
		b.sequence = e.sequence;
		b.flags = (e.monotonic ? V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC
				       : V4L2_BUF_FLAG_TIMESTAMP_UNKNOWN) |
			  (e.kind == Event::Flagged ? V4L2_BUF_FLAG_ERROR : 0);
		b.timestamp.tv_sec = e.timestamp_us / 1000000;
		b.timestamp.tv_usec = e.timestamp_us % 1000000;
		return 0;
	}

	std::vector<std::vector<std::uint8_t>> memory_;
};

} // namespace handtrack::testing
