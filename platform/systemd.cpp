#include "systemd.hpp"

#include <cerrno>
#include <charconv>
#include <cstdlib>
#include <cstring>

#include <fcntl.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

namespace handtrack
{

namespace
{

// The first descriptor systemd passes (SD_LISTEN_FDS_START).
constexpr int kFirstPassedFd = 3;

bool number(const char *text, long long &out)
{
	if (text == nullptr || *text == '\0')
		return false;
	const char *end = text + std::strlen(text);
	const auto r = std::from_chars(text, end, out);
	return r.ec == std::errc() && r.ptr == end;
}

} // namespace

SystemdNotifier SystemdNotifier::from_environment()
{
	SystemdNotifier n;
	if (const char *socket = std::getenv("NOTIFY_SOCKET");
	    socket != nullptr && (socket[0] == '/' || socket[0] == '@'))
		n.address_ = socket;
	long long usec = 0, pid = 0;
	const bool ours = !number(std::getenv("WATCHDOG_PID"), pid) || pid == ::getpid();
	if (ours && number(std::getenv("WATCHDOG_USEC"), usec) && usec > 0)
		n.watchdog_ = std::chrono::microseconds(usec);
	return n;
}

bool SystemdNotifier::notify(std::string_view state) const
{
	if (!active())
		return false;
	sockaddr_un addr{};
	addr.sun_family = AF_UNIX;
	if (address_.size() >= sizeof addr.sun_path)
		return false;
	std::memcpy(addr.sun_path, address_.data(), address_.size());
	socklen_t length = socklen_t(offsetof(sockaddr_un, sun_path) + address_.size());
	if (address_[0] == '@')
		addr.sun_path[0] = '\0'; // abstract: no terminating NUL counted
	else
		length += 1;
	const int fd = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
	if (fd < 0)
		return false;
	const ssize_t sent = ::sendto(fd, state.data(), state.size(), MSG_NOSIGNAL,
				      reinterpret_cast<const sockaddr *>(&addr), length);
	::close(fd);
	return sent == ssize_t(state.size());
}

int activated_socket(std::string *error)
{
	long long pid = 0, count = 0;
	if (!number(std::getenv("LISTEN_PID"), pid) || pid != ::getpid() ||
	    !number(std::getenv("LISTEN_FDS"), count) || count == 0)
		return -1;
	const auto refuse = [&](const std::string &why) {
		if (error)
			*error = "socket activation: " + why;
		return -1;
	};
	if (count != 1)
		return refuse("systemd passed " + std::to_string(count) +
			      " descriptors; handtrackd.socket listens on one");
	const int fd = kFirstPassedFd;
	int type = 0, listening = 0, family = 0;
	socklen_t n = sizeof type;
	if (::getsockopt(fd, SOL_SOCKET, SO_TYPE, &type, &n) != 0)
		return refuse("descriptor 3 is not a socket");
	n = sizeof listening;
	::getsockopt(fd, SOL_SOCKET, SO_ACCEPTCONN, &listening, &n);
	n = sizeof family;
	::getsockopt(fd, SOL_SOCKET, SO_DOMAIN, &family, &n);
	if (type != SOCK_STREAM || !listening || family != AF_UNIX)
		return refuse("descriptor 3 is not a listening UNIX stream socket");
	// The publisher polls it; accept must never block.
	::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) | O_NONBLOCK);
	::fcntl(fd, F_SETFD, FD_CLOEXEC);
	// Not passed on to anything this process starts.
	::unsetenv("LISTEN_PID");
	::unsetenv("LISTEN_FDS");
	::unsetenv("LISTEN_FDNAMES");
	return fd;
}

} // namespace handtrack
