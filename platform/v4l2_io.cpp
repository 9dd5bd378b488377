#include "v4l2_io.hpp"

#include <fcntl.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

namespace handtrack
{

namespace
{

class SystemV4l2Io final : public V4l2Io
{
public:
	int open(const char *path, int flags) override { return ::open(path, flags); }
	int close(int fd) override { return ::close(fd); }
	int ioctl(int fd, unsigned long request, void *arg) override
	{
		return ::ioctl(fd, request, arg);
	}
	void *mmap(std::size_t length, int fd, off_t offset) override
	{
		return ::mmap(nullptr, length, PROT_READ | PROT_WRITE, MAP_SHARED, fd, offset);
	}
	int munmap(void *address, std::size_t length) override { return ::munmap(address, length); }
	int poll(int fd, short events, int timeout_ms, short *revents) override
	{
		pollfd p{fd, events, 0};
		const int n = ::poll(&p, 1, timeout_ms);
		*revents = p.revents;
		return n;
	}
};

} // namespace

V4l2Io &system_v4l2_io()
{
	static SystemV4l2Io io;
	return io;
}

} // namespace handtrack
