// systemd's two protocols as handtrackd speaks them (platform/systemd.hpp): readiness and the
// watchdog over $NOTIFY_SOCKET, and socket activation (fd 3, LISTEN_FDS, LISTEN_PID), each
// through the real daemon binary, as systemd would start it.
#include "../platform/systemd.hpp"
#include "../platform/unix_socket.hpp"

#include "test_data.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <iterator>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <csignal>
#include <fcntl.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

using namespace handtrack;
using namespace std::chrono_literals;
using handtrack::test::emulation_scaled;

namespace
{

class TempPath
{
public:
	explicit TempPath(const std::string &name)
	    : path_(std::filesystem::temp_directory_path() /
		    ("htsd-" + std::to_string(::getpid()) + "-" + name))
	{
		std::filesystem::remove(path_);
	}
	~TempPath() { std::filesystem::remove(path_); }
	std::string str() const { return path_.string(); }

private:
	std::filesystem::path path_;
};

// A datagram socket standing in for systemd's notification socket.
class NotifySocket
{
public:
	// path "@name" binds in the abstract namespace.
	explicit NotifySocket(const std::string &path)
	    : fd_(::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0))
	{
		sockaddr_un addr{};
		addr.sun_family = AF_UNIX;
		std::memcpy(addr.sun_path, path.data(), path.size());
		socklen_t length = socklen_t(offsetof(sockaddr_un, sun_path) + path.size());
		if (path[0] == '@')
			addr.sun_path[0] = '\0';
		else
			length += 1;
		bound_ = ::bind(fd_.get(), reinterpret_cast<const sockaddr *>(&addr), length) == 0;
	}
	bool bound() const { return bound_; }
	std::optional<std::string> next(std::chrono::milliseconds timeout)
	{
		pollfd p{fd_.get(), POLLIN, 0};
		if (::poll(&p, 1, int(emulation_scaled(timeout).count())) != 1)
			return std::nullopt;
		char buffer[512];
		const ssize_t n = ::recv(fd_.get(), buffer, sizeof buffer, 0);
		if (n < 0)
			return std::nullopt;
		return std::string(buffer, std::size_t(n));
	}

private:
	UniqueFd fd_;
	bool bound_ = false;
};

// Environment variables set for one scope.
class ScopedEnv
{
public:
	ScopedEnv(std::initializer_list<std::pair<std::string, std::string>> vars) : vars_(vars)
	{
		for (const auto &[k, v] : vars_)
			::setenv(k.c_str(), v.c_str(), 1);
	}
	~ScopedEnv()
	{
		for (const auto &[k, v] : vars_)
			::unsetenv(k.c_str());
	}

private:
	std::vector<std::pair<std::string, std::string>> vars_;
};

// handtrackd started as systemd starts a service: in a child that sets env (LISTEN_PID to its own
// pid when passing a socket) and puts listen_fd at descriptor 3.
pid_t start_daemon(const std::vector<std::string> &args,
		   const std::vector<std::pair<std::string, std::string>> &env, int listen_fd = -1,
		   int second_fd = -1, const std::string &stderr_path = "/dev/null")
{
	const pid_t pid = ::fork();
	if (pid != 0)
		return pid;
	for (const auto &[k, v] : env)
		::setenv(k.c_str(), v.c_str(), 1);
	if (listen_fd >= 0) {
		// dup2 onto itself keeps close-on-exec, so clear it as systemd passes descriptors.
		::dup2(listen_fd, 3);
		::fcntl(3, F_SETFD, 0);
		if (second_fd >= 0) {
			::dup2(second_fd, 4);
			::fcntl(4, F_SETFD, 0);
		}
		::setenv("LISTEN_FDS", second_fd >= 0 ? "2" : "1", 1);
		::setenv("LISTEN_PID", std::to_string(::getpid()).c_str(), 1);
	}
	std::vector<std::string> all = {HANDTRACKD};
	all.insert(all.end(), args.begin(), args.end());
	std::vector<char *> argv;
	for (std::string &a : all)
		argv.push_back(a.data());
	argv.push_back(nullptr);
	::dup2(::open("/dev/null", O_WRONLY), 1);
	::dup2(::open(stderr_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644), 2);
	::execv(HANDTRACKD, argv.data());
	::_exit(127);
}

int wait_exit(pid_t pid, std::chrono::seconds timeout = 30s)
{
	const auto deadline = std::chrono::steady_clock::now() + emulation_scaled(timeout);
	int status = 0;
	while (std::chrono::steady_clock::now() < deadline) {
		if (::waitpid(pid, &status, WNOHANG) == pid)
			return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
		std::this_thread::sleep_for(5ms);
	}
	::kill(pid, SIGKILL);
	::waitpid(pid, &status, 0);
	return -1;
}

} // namespace

TEST(SystemdNotifier, InactiveWithoutNotifySocket)
{
	::unsetenv("NOTIFY_SOCKET");
	::unsetenv("WATCHDOG_USEC");
	const SystemdNotifier n = SystemdNotifier::from_environment();
	EXPECT_FALSE(n.active());
	EXPECT_FALSE(n.notify("READY=1"));
	EXPECT_EQ(n.watchdog_timeout().count(), 0);
}

TEST(SystemdNotifier, SendsToAPathAndToTheAbstractNamespace)
{
	TempPath path("notify");
	NotifySocket file(path.str());
	ASSERT_TRUE(file.bound());
	{
		ScopedEnv env({{"NOTIFY_SOCKET", path.str()}});
		ASSERT_TRUE(SystemdNotifier::from_environment().notify("READY=1"));
		EXPECT_EQ(file.next(1s), "READY=1");
	}
	const std::string abstract = "@handtrack-test-" + std::to_string(::getpid());
	NotifySocket hidden(abstract);
	ASSERT_TRUE(hidden.bound());
	ScopedEnv env({{"NOTIFY_SOCKET", abstract}});
	ASSERT_TRUE(SystemdNotifier::from_environment().notify("STOPPING=1"));
	EXPECT_EQ(hidden.next(1s), "STOPPING=1");
}

TEST(SystemdNotifier, TheWatchdogIsOursOnlyWhenItsPidIsOurs)
{
	{
		ScopedEnv env({{"WATCHDOG_USEC", "500000"}});
		EXPECT_EQ(SystemdNotifier::from_environment().watchdog_timeout(), 500000us);
	}
	{
		ScopedEnv env({{"WATCHDOG_USEC", "500000"},
			       {"WATCHDOG_PID", std::to_string(::getpid())}});
		EXPECT_EQ(SystemdNotifier::from_environment().watchdog_timeout(), 500000us);
	}
	ScopedEnv env({{"WATCHDOG_USEC", "500000"}, {"WATCHDOG_PID", "1"}});
	EXPECT_EQ(SystemdNotifier::from_environment().watchdog_timeout().count(), 0);
}

TEST(SystemdNotifier, NoActivationUnlessItNamesThisProcess)
{
	std::string error;
	{
		ScopedEnv env({{"LISTEN_FDS", "1"}, {"LISTEN_PID", "1"}});
		EXPECT_EQ(activated_socket(&error), -1);
		EXPECT_EQ(error, "");
	}
	::unsetenv("LISTEN_FDS");
	::unsetenv("LISTEN_PID");
	EXPECT_EQ(activated_socket(&error), -1);
	EXPECT_EQ(error, "");
}

TEST(DaemonUnderSystemd, SaysReadyFeedsTheWatchdogAndSaysStopping)
{
	TempPath notify("notify-d"), socket("d.sock");
	NotifySocket systemd(notify.str());
	ASSERT_TRUE(systemd.bound());
	const pid_t pid =
		start_daemon({"--socket", socket.str(), "--source", "synthetic:basic", "--loop"},
			     {{"NOTIFY_SOCKET", notify.str()}, {"WATCHDOG_USEC", "300000"}});
	ASSERT_GT(pid, 0);
	EXPECT_EQ(systemd.next(30s), "READY=1\nSTATUS=tracking synthetic:basic");
	EXPECT_TRUE(std::filesystem::exists(socket.str())) << "READY before the socket was there";
	// Fed at a third of the 0.3 s timeout: at least 3 in the next second, each WATCHDOG=1.
	int pings = 0;
	const auto until = std::chrono::steady_clock::now() + emulation_scaled(1s);
	while (std::chrono::steady_clock::now() < until)
		if (auto m = systemd.next(200ms)) {
			EXPECT_EQ(*m, "WATCHDOG=1");
			++pings;
		}
	EXPECT_GE(pings, 3);
	::kill(pid, SIGTERM);
	std::optional<std::string> m;
	while ((m = systemd.next(5s)) && *m == "WATCHDOG=1") {
	}
	EXPECT_EQ(m, "STOPPING=1");
	EXPECT_EQ(wait_exit(pid), 0);
}

TEST(DaemonUnderSystemd, ServesTheSocketItWasPassedAndLeavesItInPlace)
{
	TempPath path("activated.sock");
	ListenError kind;
	std::string error;
	UniqueFd listener = listen_unix(path.str(), kind, &error);
	ASSERT_TRUE(listener) << error;
	// The daemon's own --socket is elsewhere: activation wins, and nothing is made there.
	TempPath unused("unused.sock"), log("activated.log");
	const pid_t pid =
		start_daemon({"--socket", unused.str(), "--source", "synthetic:basic", "--loop"},
			     {}, listener.get(), -1, log.str());
	ASSERT_GT(pid, 0);
	UniqueFd client;
	const auto deadline = std::chrono::steady_clock::now() + emulation_scaled(30s);
	while (!client && std::chrono::steady_clock::now() < deadline) {
		client = connect_unix(path.str(), nullptr);
		if (!client)
			std::this_thread::sleep_for(20ms);
	}
	ASSERT_TRUE(client);
	LineReader reader(client.get());
	std::string line;
	ASSERT_EQ(reader.next(line, emulation_scaled(30s)), LineReader::Status::Line)
		<< std::ifstream(log.str()).rdbuf();
	EXPECT_EQ(line.rfind("{\"class\":\"VERSION\"", 0), 0u) << line;
	EXPECT_FALSE(std::filesystem::exists(unused.str()));
	::kill(pid, SIGTERM);
	EXPECT_EQ(wait_exit(pid), 0);
	EXPECT_TRUE(std::filesystem::exists(path.str()))
		<< "the socket's owner (systemd) removes it";
}

TEST(DaemonUnderSystemd, AnActivationItCannotUseIsOneClearLine)
{
	TempPath a("a.sock"), b("b.sock"), log("two.log");
	ListenError kind;
	UniqueFd first = listen_unix(a.str(), kind, nullptr);
	UniqueFd second = listen_unix(b.str(), kind, nullptr);
	ASSERT_TRUE(first && second);
	const pid_t pid = start_daemon({"--source", "synthetic:basic", "--socket", a.str()}, {},
				       first.get(), second.get(), log.str());
	EXPECT_EQ(wait_exit(pid), 1);
	std::ifstream in(log.str());
	const std::string text(std::istreambuf_iterator<char>(in), {});
	EXPECT_NE(text.find("handtrackd: socket activation: systemd passed 2 descriptors; "
			    "handtrackd.socket listens on one"),
		  std::string::npos)
		<< text;
}
