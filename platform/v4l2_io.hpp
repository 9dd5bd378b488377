// The system calls a V4L2 capture device is driven through, behind one small interface so the
// camera's state machine (v4l2_camera.hpp) can be tested against a scripted fake device as well
// as run on a real kernel. Each call behaves as its system call: -1 (or MAP_FAILED) with errno
// set on failure.
#pragma once

#include <cstddef>

#include <sys/types.h>

namespace handtrack
{

class V4l2Io
{
public:
	virtual ~V4l2Io() = default;
	virtual int open(const char *path, int flags) = 0;
	virtual int close(int fd) = 0;
	virtual int ioctl(int fd, unsigned long request, void *arg) = 0;
	virtual void *mmap(std::size_t length, int fd, off_t offset) = 0;
	virtual int munmap(void *address, std::size_t length) = 0;
	// poll(2) on one descriptor: > 0 with *revents set, 0 on timeout, -1 on error.
	virtual int poll(int fd, short events, int timeout_ms, short *revents) = 0;
};

// The real kernel's calls.
V4l2Io &system_v4l2_io();

} // namespace handtrack
