// systemd integration without libsystemd: the two small protocols a service speaks.
// - Readiness and the watchdog (sd_notify(3)): datagrams such as "READY=1" or "WATCHDOG=1" to
//   the socket named by $NOTIFY_SOCKET, when systemd started us as Type=notify.
// - Socket activation (sd_listen_fds(3)): systemd binds handtrackd.socket itself and passes the
//   listening descriptor as fd 3, with LISTEN_FDS=1 and LISTEN_PID naming this process.
// Both read the environment once at start, and do nothing when it does not ask for them.
#pragma once

#include <chrono>
#include <string>
#include <string_view>

namespace handtrack
{

class SystemdNotifier
{
public:
	// From NOTIFY_SOCKET, WATCHDOG_USEC and WATCHDOG_PID.
	static SystemdNotifier from_environment();

	bool active() const { return !address_.empty(); }
	// One state line, such as "READY=1"; false if it could not be sent (or inactive).
	bool notify(std::string_view state) const;
	// How often systemd wants WATCHDOG=1 at the latest; zero without a watchdog.
	std::chrono::microseconds watchdog_timeout() const { return watchdog_; }

private:
	std::string address_; // a path, or "@name" for the abstract namespace
	std::chrono::microseconds watchdog_{0};
};

// The listening socket systemd passed, or -1 when this process was not socket-activated. An
// activation that cannot be used (several descriptors, not a listening UNIX stream socket) is
// -1 with *error saying why.
int activated_socket(std::string *error);

} // namespace handtrack
