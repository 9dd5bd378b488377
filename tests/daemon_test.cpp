// handtrackd end to end: the real binary, its real socket, real frames (synthetic scenes with
// exact truth, and a real clip when ../shared/data is there).
#include "daemon_harness.hpp"

#include "handtrack/config.hpp"
#include "handtrack/profile.hpp"
#include "handtrack/protocol.hpp"
#include "handtrack/source.hpp"
#include "handtrack/synthetic_scene.hpp"
#include "handtrack/tracker.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <thread>

#include <grp.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

using namespace handtrack;
using namespace handtrack::test;
namespace fs = std::filesystem;

namespace
{

#if defined(__SANITIZE_THREAD__)
// Under ThreadSanitizer (scripts/tsan) the in-process tracker runs without OpenCV's TBB pool,
// whose uninstrumented hand-overs would be reported as races; the daemon gets --threads 1.
const bool opencv_serial = [] {
	cv::setNumThreads(1);
	return true;
}();
#endif

class DaemonTest : public DaemonFixture
{
};

double distance(const json &hand, const cv::Point2d &p)
{
	return std::hypot(hand["x"].get<double>() - p.x, hand["y"].get<double>() - p.y);
}

// Checks the accounting of one complete stream seen from its first report: seq counts
// reports from 0 without a gap, frames only grow, and the frames skipped between two reports
// are exactly the growth of "dropped" between them. Returns the frames reported.
std::vector<std::int64_t> check_accounting(const std::vector<json> &reports)
{
	std::vector<std::int64_t> frames;
	std::int64_t dropped_before = 0, last_frame = -1;
	for (std::size_t i = 0; i < reports.size(); ++i) {
		const json &r = reports[i];
		EXPECT_EQ(r["seq"].get<std::int64_t>(), std::int64_t(i));
		const std::int64_t frame = r["frame"], dropped = r["dropped"];
		EXPECT_GT(frame, last_frame) << "report " << i;
		EXPECT_EQ(frame - last_frame - 1, dropped - dropped_before)
			<< "frames " << last_frame << ".." << frame << ": skipped frames must be "
			<< "exactly the ones counted as dropped";
		EXPECT_LE(r["t_capture_ns"].get<std::int64_t>(),
			  r["t_publish_ns"].get<std::int64_t>());
		last_frame = frame;
		dropped_before = dropped;
		frames.push_back(frame);
	}
	return frames;
}

// A client that stops reading: it watches, then asks for a few thousand STATUS replies it
// never reads, so its socket and its buffer in the daemon fill within a few frames whatever
// the frame rate (ThreadSanitizer builds track at a few frames per second).
void stall(Client &c)
{
	const int small = 4096;
	setsockopt(c.fd(), SOL_SOCKET, SO_RCVBUF, &small, sizeof small);
	ASSERT_TRUE(c.send("?WATCH={\"enable\":true}"));
	std::string flood;
	for (int i = 0; i < 3000; ++i)
		flood += "?STATUS;\n";
	ASSERT_TRUE(send_all(c.fd(), flood));
}

} // namespace

TEST_F(DaemonTest, TheSocketIsForItsOwnerAndGroupOnly)
{
	{
		auto d = start({"--source", "synthetic:basic", "--wait-clients", "1"});
		struct stat st;
		ASSERT_EQ(::stat(socket_.c_str(), &st), 0);
		EXPECT_TRUE(S_ISSOCK(st.st_mode));
		EXPECT_EQ(st.st_mode & 07777, 0660u) << std::oct << (st.st_mode & 07777);
		EXPECT_EQ(st.st_gid, ::getegid());
	}
	// A group by name, other than the daemon's own so that the chown shows: root may give the
	// socket to any group, anyone else to a group they are in.
	gid_t other = ::getegid();
	if (::geteuid() == 0) {
		for (const char *name : {"video", "daemon", "users", "nogroup"})
			if (const struct group *g = ::getgrnam(name);
			    g && g->gr_gid != ::getegid()) {
				other = g->gr_gid;
				break;
			}
	} else {
		gid_t groups[64];
		const int n = ::getgroups(64, groups);
		for (int i = 0; i < n; ++i)
			if (groups[i] != ::getegid())
				other = groups[i];
	}
	if (other == ::getegid())
		GTEST_SKIP() << "no group other than the daemon's own to give the socket to";
	const struct group *named = ::getgrgid(other);
	ASSERT_NE(named, nullptr);
	auto d = start({"--source", "synthetic:basic", "--wait-clients", "1", "--socket-group",
			named->gr_name});
	struct stat st;
	ASSERT_EQ(::stat(socket_.c_str(), &st), 0);
	EXPECT_EQ(st.st_mode & 07777, 0660u);
	EXPECT_EQ(st.st_gid, other);
	Client c(socket_);
	EXPECT_TRUE(c.connected()) << c.error();
}

TEST(IpSocketsOf, FindsAListeningTcpSocketOfThisProcess)
{
	const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
	ASSERT_GE(fd, 0);
	sockaddr_in address{};
	address.sin_family = AF_INET;
	address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
	ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr *>(&address), sizeof address), 0);
	ASSERT_EQ(::listen(fd, 1), 0);
	socklen_t length = sizeof address;
	ASSERT_EQ(::getsockname(fd, reinterpret_cast<sockaddr *>(&address), &length), 0);
	char expected[32];
	std::snprintf(expected, sizeof expected, "tcp 0100007F:%04X", ntohs(address.sin_port));
	EXPECT_EQ(ip_sockets_of(::getpid()), std::vector<std::string>{expected});
	::close(fd);
	EXPECT_EQ(ip_sockets_of(::getpid()), std::vector<std::string>{});
}

TEST_F(DaemonTest, OpensNoNetworkSocket)
{
	// The protocol is UNIX-socket only: a daemon serving clients holds no TCP, UDP or raw
	// socket at all.
	auto d = start({"--source", "synthetic:basic", "--loop"});
	auto watcher = connect();
	ASSERT_TRUE(watcher->send("?WATCH={\"enable\":true}"));
	ASSERT_TRUE(watcher->next_of("HANDS"));
	// The check reads the daemon's sockets: its listener and the watcher's connection at
	// least (IpSocketsOf above shows it tells an IP socket when there is one).
	int sockets = 0;
	for (const auto &fd :
	     std::filesystem::directory_iterator("/proc/" + std::to_string(d->pid()) + "/fd")) {
		std::error_code ec;
		sockets += std::filesystem::read_symlink(fd.path(), ec)
				   .string()
				   .rfind("socket:[", 0) == 0;
	}
	ASSERT_GE(sockets, 2);
	EXPECT_EQ(ip_sockets_of(d->pid()), std::vector<std::string>{});
}

// The files a process has mapped (libraries, plugins), from /proc/PID/maps.
std::vector<std::string> mapped_files(pid_t pid)
{
	std::ifstream maps("/proc/" + std::to_string(pid) + "/maps");
	std::vector<std::string> files;
	for (std::string line; std::getline(maps, line);) {
		const std::size_t slash = line.find('/');
		if (slash != std::string::npos)
			files.push_back(line.substr(slash));
	}
	return files;
}

bool maps_any(const std::vector<std::string> &files, const std::string &part)
{
	return std::any_of(files.begin(), files.end(),
			   [&](const std::string &f) { return f.find(part) != std::string::npos; });
}

TEST_F(DaemonTest, MapsNoVideoCodecLibrariesUnlessItReadsAFile)
{
	// OpenCV's videoio and imgcodecs, with GDAL, GDCM, FFmpeg and the rest behind them, were
	// half of the daemon's resident memory: it encodes its overlay without them and loads
	// them, through its file-source plugin, only for a file: source. libcamera (GnuTLS,
	// LTTng, ...) likewise comes from a plugin, for a libcamera: source or a camera search.
	const std::string overlay = dir_.path() + "/overlay";
	ASSERT_TRUE(fs::create_directory(overlay));
	{
		auto d = start({"--source", "synthetic:basic", "--loop", "--overlay", overlay});
		auto c = connect();
		ASSERT_TRUE(c->send("?WATCH={\"enable\":true}"));
		for (int i = 0; i < 3; ++i)
			ASSERT_TRUE(c->next_of("HANDS")) << d->log();
		const std::vector<std::string> files = mapped_files(d->pid());
		ASSERT_TRUE(maps_any(files, "libopencv_core")) << "the maps were not read";
		for (const char *library :
		     {"libopencv_videoio", "libopencv_imgcodecs", "libgdal", "libavcodec",
		      "file_source.so", "libcamera", "libgnutls", "liblttng-ust"})
			EXPECT_FALSE(maps_any(files, library)) << library;
	}
	const fs::path clip = data_dir() / "eval/clips/slp_soup.mp4";
	if (!fs::exists(clip))
		GTEST_SKIP() << "real clip absent: " << clip << " (set HANDTRACK_DATA)";
	auto d = start({"--source", "file:" + clip.string(), "--wait-clients", "1"});
	auto c = connect();
	ASSERT_TRUE(c->send("?WATCH={\"enable\":true}"));
	ASSERT_TRUE(c->next_of("HANDS")) << d->log();
	const std::vector<std::string> files = mapped_files(d->pid());
	EXPECT_TRUE(maps_any(files, "file_source.so"));
	EXPECT_TRUE(maps_any(files, "libopencv_videoio"));
}

// A field of /proc/PID/status in kB (VmHWM, VmRSS); -1 if it cannot be read.
long status_kb(pid_t pid, const std::string &field)
{
	std::ifstream status("/proc/" + std::to_string(pid) + "/status");
	for (std::string line; std::getline(status, line);)
		if (line.rfind(field + ":", 0) == 0)
			return std::stol(line.substr(field.size() + 1));
	return -1;
}

TEST_F(DaemonTest, PhoneMidDetectionPeakResidentSetIsNearItsProfilesMemory)
{
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
	GTEST_SKIP() << "a sanitizer's shadow memory and allocator are not the daemon's";
#endif
	if (emulated())
		GTEST_SKIP() << "under emulation the resident set is the emulator's too";
	// memory_mb (profiles/profiles.json) is the daemon's peak resident set on that board,
	// here in the unit of docs/results/performance.md (VmHWM's kB / 1000). phone-mid DTL on
	// the synthetic scene, past its first loop (frame 120, where the scene was rendered
	// again) and the start-up: 47.0 to 48.2 MB on x86-64 (scripts/memory-profile), at its
	// 48 MB within the runs' spread but not below it with room; allowed 2 MB over until it
	// is. The parts measured away fail it if they come back: per-thread malloc arenas (12
	// MB), libcamera mapped (5 MB), the scene rendered again at a loop (10 MB).
	Profile profile;
	std::string error;
	ASSERT_TRUE(find_profile(default_profiles_path(), "phone-mid", profile, &error)) << error;
	auto d = start({"--source", "synthetic:basic", "--loop", "--fast", "--profile", "phone-mid",
			"--mode", "DTL"});
	auto c = connect();
	ASSERT_TRUE(c->send("?WATCH={\"enable\":true}"));
	int frame = 0;
	while (frame < 300) {
		const auto report = c->next_of("HANDS");
		ASSERT_TRUE(report) << d->log();
		frame = (*report)["frame"].get<int>();
	}
	const long peak_kb = status_kb(d->pid(), "VmHWM");
	ASSERT_GT(peak_kb, 0);
	EXPECT_LE(double(peak_kb) / 1000.0, double(profile.memory_mb) + 2.0)
		<< "VmHWM " << peak_kb << " kB, VmRSS " << status_kb(d->pid(), "VmRSS") << " kB";
}

TEST_F(DaemonTest, TheOverlayStreamIsItsOnlyNetworkSocketAndOnLoopback)
{
	auto d =
		start({"--source", "synthetic:basic", "--loop", "--overlay", "http://127.0.0.1:0"});
	int port = 0;
	for (int i = 0; i < 500 && port == 0; ++i) {
		const std::string log = d->log();
		const std::size_t at = log.find("http://127.0.0.1:");
		if (at != std::string::npos)
			port = std::atoi(log.c_str() + at + 17);
		else
			std::this_thread::sleep_for(10ms);
	}
	ASSERT_GT(port, 0) << d->log();
	char expected[32];
	std::snprintf(expected, sizeof expected, "tcp 0100007F:%04X", port);
	EXPECT_EQ(ip_sockets_of(d->pid()), std::vector<std::string>{expected});
}

TEST_F(DaemonTest, GreetsWithVersionFirst)
{
	auto d = start({"--source", "synthetic:basic", "--wait-clients", "1"});
	Client c(socket_);
	ASSERT_TRUE(c.connected()) << c.error();
	auto first = c.line();
	ASSERT_TRUE(first);
	EXPECT_EQ(*first, "{\"class\":\"VERSION\",\"release\":\"" HANDTRACK_VERSION
			  "\",\"proto_major\":1,\"proto_minor\":3}");
	ASSERT_TRUE(c.send("?VERSION;"));
	EXPECT_EQ(c.line(), first);
}

TEST_F(DaemonTest, EveryFrameIsReportedOrCountedAsDropped)
{
	// Unpaced with two slots: rendering outruns tracking, so frames are dropped.
	const int frames = 120;
	auto d = start({"--source", "synthetic:crossing", "--fast", "--ring-slots", "2", "--frames",
			std::to_string(frames), "--wait-clients", "1"});
	auto c = connect();
	ASSERT_TRUE(c->send("?WATCH={\"enable\":true}"));
	const std::vector<json> reports = hands_of(c->rest());
	EXPECT_EQ(d->wait(), 0) << d->log();
	ASSERT_FALSE(reports.empty());
	const std::vector<std::int64_t> seen = check_accounting(reports);
	// The newest frame is never the one dropped, so the stream ends on the last frame and
	// the last report's count is final.
	EXPECT_EQ(seen.back(), frames - 1);
	const std::int64_t dropped = reports.back()["dropped"];
	EXPECT_EQ(std::int64_t(reports.size()) + dropped, frames);
	EXPECT_GT(dropped, 0) << "the drop path was not exercised";
	EXPECT_NE(d->log().find(std::to_string(dropped) + " dropped"), std::string::npos)
		<< d->log();
}

TEST_F(DaemonTest, NoDropReportsEveryFrameWithinTenPixelsOfTheTruth)
{
	for (const std::string scene : {"basic", "crossing"}) {
		SCOPED_TRACE(scene);
		auto d = start({"--source", "synthetic:" + scene, "--fast", "--no-drop",
				"--wait-clients", "1"});
		auto c = connect();
		ASSERT_TRUE(c->send("?WATCH={\"enable\":true}"));
		const std::vector<json> reports = hands_of(c->rest());
		EXPECT_EQ(d->wait(), 0) << d->log();
		SyntheticScene truth_scene(scene);
		ASSERT_EQ(int(reports.size()), truth_scene.frame_count());
		check_accounting(reports);
		int checked = 0;
		cv::Mat image;
		for (const json &r : reports) {
			const int frame = r["frame"];
			EXPECT_EQ(r["dropped"], 0);
			SceneTruth truth;
			truth_scene.render(frame, image, truth);
			for (const char *side : {"right", "left"}) {
				const HandTruth &t = side[0] == 'r' ? truth.right : truth.left;
				if (!t.visible || t.occluded_fraction > 0.25)
					continue;
				++checked;
				ASSERT_TRUE(r[side].contains("x"))
					<< "frame " << frame << " " << side;
				EXPECT_LE(distance(r[side], t.centre), 10.0)
					<< "frame " << frame << " " << side << ": "
					<< r[side].dump();
			}
		}
		EXPECT_GT(checked, truth_scene.frame_count());
	}
}

TEST_F(DaemonTest, DetectionModeTracksAndSaysSo)
{
	// DT with the shipped model, the same frames through the same tracker in this
	// process: the daemon's reports are that tracker's, and say "DT".
	auto d = start({"--source", "synthetic:basic", "--frames", "30", "--no-drop", "--mode",
			"DT", "--wait-clients", "1"});
	auto c = connect();
	ASSERT_TRUE(c->send("?WATCH={\"enable\":true}"));
	const std::vector<json> reports = hands_of(c->rest());
	EXPECT_EQ(d->wait(), 0) << d->log();
	ASSERT_EQ(reports.size(), 30u);
	Config config = Config::defaults();
	config.mode = Mode::DT;
	std::string error;
	auto tracker = Tracker::create(config, &error);
	ASSERT_TRUE(tracker) << error;
	SyntheticScene scene("basic");
	cv::Mat frame;
	SceneTruth truth;
	for (const json &r : reports) {
		EXPECT_EQ(r["mode"], "DT");
		scene.render(r["frame"].get<int>(), frame, truth);
		const FrameResult mine = tracker->process(frame);
		for (Side s : kSides) {
			const json &h = r[side_name(s)];
			EXPECT_EQ(h["state"], state_name(mine.hands[index(s)].state)) << r.dump();
			if (h.contains("x")) {
				EXPECT_NEAR(h["x"].get<double>(), mine.hands[index(s)].ellipse.cx,
					    0.05 + 1e-9); // reports carry 0.1 px
			}
		}
	}
}

TEST_F(DaemonTest, ProfileResizesTheSourceAndSetsTheMode)
{
	// phone-low (profiles/profiles.json): 320x240, DTL. The scene renders at 640x480; the
	// daemon resizes each frame before the ring, and tracks as this process does on the
	// same resized frames.
	auto d = start({"--source", "synthetic:basic", "--frames", "20", "--no-drop", "--profile",
			"phone-low", "--wait-clients", "1"});
	auto c = connect();
	ASSERT_TRUE(c->send("?WATCH={\"enable\":true}"));
	const std::vector<json> reports = hands_of(c->rest());
	EXPECT_EQ(d->wait(), 0) << d->log();
	ASSERT_EQ(reports.size(), 20u);
	EXPECT_NE(d->log().find("at 320x240"), std::string::npos) << d->log();
	// The profile's own parameters too (its "set", if any).
	Profile profile;
	std::string error;
	ASSERT_TRUE(find_profile(default_profiles_path(), "phone-low", profile, &error)) << error;
	Config config;
	ASSERT_TRUE(Config::from_preset_and_overrides("default", profile.sets, config, &error))
		<< error;
	config.mode = Mode::DTL;
	auto tracker = Tracker::create(config, &error);
	ASSERT_TRUE(tracker) << error;
	SyntheticScene scene("basic");
	cv::Mat frame, small;
	SceneTruth truth;
	for (const json &r : reports) {
		EXPECT_EQ(r["mode"], "DTL");
		scene.render(r["frame"].get<int>(), frame, truth);
		cv::resize(frame, small, cv::Size(320, 240), 0, 0, cv::INTER_AREA);
		const FrameResult mine = tracker->process(small);
		for (Side s : kSides) {
			const json &h = r[side_name(s)];
			EXPECT_EQ(h["state"], state_name(mine.hands[index(s)].state)) << r.dump();
			if (h.contains("x")) {
				EXPECT_LT(h["x"].get<double>(), 320.0) << r.dump();
				EXPECT_NEAR(h["x"].get<double>(), mine.hands[index(s)].ellipse.cx,
					    0.05 + 1e-9);
			}
		}
	}
}

TEST_F(DaemonTest, PacedAtTheSourceFrameRate)
{
	// 30 fps: frame k is handed on no earlier than its slot in the schedule.
	// --no-drop: on a loaded machine tracking may lag a frame, and pacing is what is tested.
	auto d = start({"--source", "synthetic:basic", "--frames", "31", "--no-drop",
			"--wait-clients", "1"});
	auto c = connect();
	ASSERT_TRUE(c->send("?WATCH={\"enable\":true}"));
	const std::vector<json> reports = hands_of(c->rest());
	EXPECT_EQ(d->wait(), 0) << d->log();
	ASSERT_EQ(reports.size(), 31u);
	const double span_ms = double(reports.back()["t_capture_ns"].get<std::int64_t>() -
				      reports.front()["t_capture_ns"].get<std::int64_t>()) /
			       1e6;
	// The schedule starts at frame 0's hand-over, so 30 periods follow it; the
	// period is whole nanoseconds, hence the 1 ms slack.
	EXPECT_GE(span_ms, 30 * 1000.0 / 30.0 - 1.0);
}

TEST_F(DaemonTest, RealClipMatchesTheSameTrackerInProcess)
{
	const fs::path clip = data_dir() / "eval/clips/slp_soup.mp4";
	if (!fs::exists(clip))
		GTEST_SKIP() << "real clip absent: " << clip << " (set HANDTRACK_DATA)";
	auto d = start({"--source", "file:" + clip.string(), "--fast", "--no-drop",
			"--wait-clients", "1"});
	auto c = connect();
	ASSERT_TRUE(c->send("?WATCH={\"enable\":true}"));
	const std::vector<json> reports = hands_of(c->rest());
	EXPECT_EQ(d->wait(), 0) << d->log();

	// The same frames through the same tracker on this thread.
	std::string error;
	auto source = open_source("file:" + clip.string(), &error);
	ASSERT_TRUE(source) << error;
	auto tracker = Tracker::create(Config::defaults(), &error);
	ASSERT_TRUE(tracker) << error;
	cv::Mat frame;
	FrameInfo info;
	std::vector<json> expected;
	while (source->read(frame, info)) {
		FrameResult r = tracker->process(frame);
		r.frame = info.sequence;
		expected.push_back(json::parse(hands_report(r, ReportContext{})));
	}
	ASSERT_EQ(reports.size(), expected.size());
	int located = 0;
	for (std::size_t i = 0; i < reports.size(); ++i) {
		for (const char *key : {"frame", "right", "left"})
			EXPECT_EQ(reports[i][key], expected[i][key]) << "frame " << i << " " << key;
		EXPECT_EQ(reports[i].contains("face"), expected[i].contains("face")) << i;
		if (expected[i].contains("face")) {
			EXPECT_EQ(reports[i]["face"], expected[i]["face"]) << i;
		}
		located += reports[i]["right"].contains("x") + reports[i]["left"].contains("x");
	}
	EXPECT_GT(located, int(reports.size())) << "the clip was barely tracked";
}

TEST_F(DaemonTest, PythonClientPrintsReports)
{
	if (std::system("python3 -c pass") != 0)
		GTEST_SKIP() << "python3 is not installed";
	auto d = start({"--source", "synthetic:basic", "--loop"});
	const std::string out = dir_.path() + "/client.out";
	const std::string command = "python3 " HANDTRACK_SOURCE_DIR
				    "/examples/client.py --socket " +
				    socket_ + " --count 5 --json > " + out;
	ASSERT_EQ(std::system(command.c_str()), 0);
	std::ifstream in(out);
	std::vector<std::string> lines;
	for (std::string l; std::getline(in, l);)
		lines.push_back(l);
	const std::vector<json> reports = hands_of(lines);
	ASSERT_EQ(lines.size(), 5u);
	ASSERT_EQ(reports.size(), 5u);
	for (std::size_t i = 1; i < reports.size(); ++i)
		EXPECT_EQ(reports[i]["seq"], reports[i - 1]["seq"].get<int>() + 1);

	const std::string rows = dir_.path() + "/rows.out";
	ASSERT_EQ(std::system(("python3 " HANDTRACK_SOURCE_DIR "/examples/client.py --socket " +
			       socket_ + " --count 2 > " + rows)
				      .c_str()),
		  0);
	std::ifstream rows_in(rows);
	std::string row;
	ASSERT_TRUE(std::getline(rows_in, row));
	EXPECT_EQ(row.rfind("frame ", 0), 0u) << row;
	EXPECT_NE(row.find(" R "), std::string::npos) << row;
}

TEST_F(DaemonTest, WatchToolPrintsRowsOrJson)
{
	auto d = start({"--source", "synthetic:basic", "--loop"});
	const std::string out = dir_.path() + "/watch.out";
	ASSERT_EQ(std::system((std::string(HANDTRACK_TOOL) + " watch --socket " + socket_ +
			       " --count 3 --json > " + out)
				      .c_str()),
		  0);
	std::ifstream in(out);
	std::vector<std::string> lines;
	for (std::string l; std::getline(in, l);)
		lines.push_back(l);
	ASSERT_EQ(lines.size(), 3u);
	EXPECT_EQ(hands_of(lines).size(), 3u);

	ASSERT_EQ(std::system((std::string(HANDTRACK_TOOL) + " watch --socket " + socket_ +
			       " --count 2 > " + out)
				      .c_str()),
		  0);
	std::ifstream rows(out);
	std::string row;
	ASSERT_TRUE(std::getline(rows, row));
	EXPECT_EQ(row.rfind("frame ", 0), 0u) << row;
	EXPECT_NE(row.find("R "), std::string::npos) << row;
	EXPECT_NE(row.find(" ms"), std::string::npos) << row;
}

TEST_F(DaemonTest, StalledClientIsDroppedWhileThreeOthersGetEveryReport)
{
	// A 16 KiB output buffer: the stalled client's socket and buffer fill at once; the daemon
	// must drop it and go on serving the other three every report.
	auto d = start({"--source", "synthetic:crossing", "--fast", "--no-drop", "--loop",
			"--frames", "300", "--client-buffer", "16384", "--wait-clients", "4"});
	auto stalled = connect();
	ASSERT_TRUE(stalled->send("?WATCH={\"enable\":true}"));
	std::vector<std::unique_ptr<Client>> readers;
	for (int i = 0; i < 3; ++i) {
		readers.push_back(connect());
		ASSERT_TRUE(readers.back()->send("?WATCH={\"enable\":true}"));
	}
	std::vector<std::vector<std::string>> got(3);
	std::vector<std::thread> threads;
	for (int i = 0; i < 3; ++i)
		threads.emplace_back([&, i] { got[i] = readers[i]->rest(); });
	// Capture starts once all four watch; the first report shows it has, and from then on
	// the first client reads nothing more.
	EXPECT_TRUE(stalled->next_of("HANDS")); // not ASSERT: the reader threads must be joined
	stall(*stalled);
	for (auto &t : threads)
		t.join();
	EXPECT_EQ(d->wait(), 0) << d->log();
	for (int i = 0; i < 3; ++i) {
		SCOPED_TRACE("reader " + std::to_string(i));
		const std::vector<json> reports = hands_of(got[i]);
		ASSERT_EQ(reports.size(), 300u);
		check_accounting(reports);
	}
	// The stalled client got what fitted, perhaps the ERROR, then the close.
	const std::vector<std::string> left = stalled->rest(10s);
	EXPECT_LT(hands_of(left).size(), 300u);
	EXPECT_NE(d->log().find("1 slow clients dropped"), std::string::npos) << d->log();
}

TEST_F(DaemonTest, StatusCountsTheSlowClientAndTheOthers)
{
	auto d = start(
		{"--source", "synthetic:crossing", "--fast", "--loop", "--client-buffer", "8192"});
	auto stalled = connect();
	stall(*stalled);
	auto watcher = connect();
	ASSERT_TRUE(watcher->send("?WATCH={\"enable\":true}"));
	auto asker = connect();
	// Wait until the stalled one is gone, asking now and then.
	json status;
	for (int attempt = 0; attempt < 400; ++attempt) {
		ASSERT_TRUE(asker->send("?STATUS;"));
		auto s = asker->next_of("STATUS");
		ASSERT_TRUE(s);
		status = *s;
		if (status["slow_clients_dropped"] == 1 && status["frames"] >= 3)
			break;
		// Keep the watcher's socket drained so that only the stalled client is slow.
		while (watcher->line(0ms)) {
		}
		std::this_thread::sleep_for(25ms);
	}
	EXPECT_EQ(status["slow_clients_dropped"], 1) << status.dump();
	EXPECT_EQ(status["clients"], 2) << status.dump();
	EXPECT_EQ(status["source"], "synthetic:crossing");
	EXPECT_EQ(status["mode"], "T");
	EXPECT_GT(status["frames"].get<int>(), 0);
	EXPECT_GT(status["fps"].get<double>(), 0.0);
	EXPECT_GT(status["uptime_s"].get<double>(), 0.0);
	// The daemon keeps room in the socket for the goodbye: after the reports it took, the
	// stalled client reads why it was dropped.
	const std::vector<std::string> last = stalled->rest(10s);
	ASSERT_FALSE(last.empty());
	const json goodbye = json::parse(last.back());
	EXPECT_EQ(goodbye["class"], "ERROR") << last.back();
	EXPECT_EQ(goodbye["message"].get<std::string>().rfind("client too slow: ", 0), 0u)
		<< last.back();
}

TEST_F(DaemonTest, EachMalformedRequestGetsAnErrorAndTheConnectionStays)
{
	auto d = start({"--source", "synthetic:basic", "--wait-clients", "1"});
	auto c = connect();
	const std::vector<std::pair<std::string, std::string>> cases = {
		{"", "empty request"},
		{"hello", "request must start with '?'"},
		{"?", "missing request class after '?'"},
		{"?FOO;", "unknown request class \"FOO\""},
		{"?WATCH={enable:true}", "invalid JSON in ?WATCH"},
		{"?WATCH=true", "?WATCH needs a JSON object: ?WATCH={\"enable\":true}"},
		{"?WATCH={}", "?WATCH needs \"enable\""},
		{"?WATCH={\"enable\":1}", "?WATCH \"enable\" must be true or false"},
		{"?POLL;x", "expected ?POLL; (no arguments)"},
		{"?" + std::string(2000, 'A'), "request longer than 1024 bytes"},
	};
	for (const auto &[request, message] : cases) {
		ASSERT_TRUE(c->send(request));
		auto reply = c->message();
		ASSERT_TRUE(reply) << request.substr(0, 40);
		EXPECT_EQ((*reply)["class"], "ERROR") << request.substr(0, 40);
		EXPECT_EQ((*reply)["message"], message) << request.substr(0, 40);
	}
	// A request in two pieces is one request.
	ASSERT_TRUE(send_all(c->fd(), "?VERS"));
	std::this_thread::sleep_for(50ms);
	ASSERT_TRUE(c->send("ION;"));
	auto version = c->message();
	ASSERT_TRUE(version);
	EXPECT_EQ((*version)["class"], "VERSION");
	// Nothing tracked yet: ?POLL; says so.
	ASSERT_TRUE(c->send("?POLL;"));
	auto poll = c->message();
	ASSERT_TRUE(poll);
	EXPECT_EQ((*poll)["class"], "ERROR");
	EXPECT_EQ((*poll)["message"], "no report yet: no frame tracked");
	// Still served: watching starts the stream, and POLL gives a report.
	ASSERT_TRUE(c->send("?WATCH={\"enable\":true}"));
	ASSERT_TRUE(c->next_of("HANDS"));
	ASSERT_TRUE(c->send("?WATCH={\"enable\":false}"));
	ASSERT_TRUE(c->send("?POLL;"));
	EXPECT_TRUE(c->next_of("HANDS"));
}

TEST_F(DaemonTest, NothingStreamsBeforeAWatch)
{
	auto d = start({"--source", "synthetic:basic", "--loop"});
	auto c = connect();
	// Frames are being tracked, yet each line that comes is the answer to a request.
	int frames = 0;
	for (int attempt = 0; attempt < 400 && frames < 5; ++attempt) {
		std::this_thread::sleep_for(50ms);
		ASSERT_TRUE(c->send("?STATUS;"));
		auto reply = c->message();
		ASSERT_TRUE(reply);
		ASSERT_EQ((*reply)["class"], "STATUS") << reply->dump();
		frames = (*reply)["frames"];
	}
	EXPECT_GE(frames, 5);
	EXPECT_FALSE(c->line(200ms)) << "a line nobody asked for";
}

TEST_F(DaemonTest, SigtermStopsCleanlyWithinOneSecond)
{
	for (int signo : {SIGTERM, SIGINT}) {
		SCOPED_TRACE(signo);
		auto d = start({"--source", "synthetic:basic", "--loop"});
		auto c = connect();
		ASSERT_TRUE(c->send("?WATCH={\"enable\":true}"));
		ASSERT_TRUE(c->next_of("HANDS"));
		const auto sent = std::chrono::steady_clock::now();
		d->signal(signo);
		EXPECT_EQ(d->wait(5s), 0) << d->log();
		const auto took = std::chrono::steady_clock::now() - sent;
		// The frames still in the ring are tracked first: under emulation (qemu-user, 5 to
		// 70 times slower) that alone can take longer than a second.
		EXPECT_LT(took, emulation_scaled(1s));
		EXPECT_FALSE(fs::exists(socket_)) << "socket file left behind";
		c->rest(5s); // reports until the close, then EOF rather than a timeout
		EXPECT_FALSE(c->line(100ms));
	}
}

TEST_F(DaemonTest, RefusesASocketOwnedByALiveDaemon)
{
	auto first = start({"--source", "synthetic:basic", "--loop"});
	Daemon second(socket_, {"--source", "synthetic:basic"}, dir_.path() + "/second.log");
	EXPECT_EQ(second.wait(), 3);
	EXPECT_NE(second.log().find("in use by a running daemon"), std::string::npos)
		<< second.log();
	auto c = connect(); // the first one still serves
	ASSERT_TRUE(c->send("?VERSION;"));
	EXPECT_TRUE(c->next_of("VERSION"));
}

TEST_F(DaemonTest, ReplacesAStaleSocketFileButNotOtherFiles)
{
	{
		// A socket file nobody listens on, as a killed daemon leaves it.
		UniqueFd fd(::socket(AF_UNIX, SOCK_STREAM, 0));
		sockaddr_un addr{};
		addr.sun_family = AF_UNIX;
		std::snprintf(addr.sun_path, sizeof addr.sun_path, "%s", socket_.c_str());
		ASSERT_EQ(::bind(fd.get(), reinterpret_cast<sockaddr *>(&addr), sizeof addr), 0);
	}
	ASSERT_TRUE(fs::exists(socket_));
	{
		auto d = start({"--source", "synthetic:basic", "--loop"});
		auto c = connect();
		d->signal(SIGTERM);
		EXPECT_EQ(d->wait(), 0);
	}
	{
		std::ofstream(socket_) << "not a socket";
		Daemon d(socket_, {"--source", "synthetic:basic"}, dir_.path() + "/file.log");
		EXPECT_EQ(d.wait(), 1);
		EXPECT_NE(d.log().find("is not a socket"), std::string::npos) << d.log();
		std::ifstream in(socket_);
		std::string content;
		std::getline(in, content);
		EXPECT_EQ(content, "not a socket");
	}
}

TEST_F(DaemonTest, BadOptionsNameTheValue)
{
	struct Case {
		std::vector<std::string> args;
		int code;
		std::string named;
	};
	const std::vector<Case> cases = {
		{{"--mode", "XYZ"}, 2, "XYZ"},
		{{"--preset", "fancy"}, 2, "fancy"},
		{{"--set", "skin.threshold=999"}, 2, "skin.threshold"},
		{{"--frames", "0"}, 2, "--frames"},
		{{"--ring-slots", "40"}, 2, "--ring-slots"},
		{{"--source", "nope:x"}, 1, "nope:x"},
		{{"--source", "file:/no/such.mp4"}, 1, "/no/such.mp4"},
		{{"--source", "synthetic:nosuch"}, 1, "nosuch"},
		{{"--bogus"}, 2, "--bogus"},
		{{"--profile", "phone-huge"}, 2, "unknown profile 'phone-huge'"},
		{{"--socket-group", "no-such-group-xyz"},
		 2,
		 "--socket-group no-such-group-xyz: no such group"},
		{{"--camera-buffers", "1"}, 2, "--camera-buffers"},
		{{"--source", "v4l2:/dev/no-such-video"},
		 1,
		 "/dev/no-such-video: cannot open: no such device"},
		{{"--source", "v4l2:/dev/video0?fmt=YUYV"}, 1, "unknown option 'fmt'"},
		{{"--source", "libcamera:/no/such/camera"},
		 1,
		 "libcamera:/no/such/camera: no such camera"},
		{{"--mode", "DT", "--set", "detection.model=/no/model.yml.gz"},
		 1,
		 "/no/model.yml.gz"},
	};
	for (const Case &c : cases) {
		Daemon d(socket_, c.args, dir_.path() + "/bad.log");
		EXPECT_EQ(d.wait(), c.code) << c.args[0] << "\n" << d.log();
		EXPECT_NE(d.log().find(c.named), std::string::npos) << d.log();
		EXPECT_FALSE(fs::exists(socket_)) << c.args[0];
	}
}

namespace
{

// Every line validated by python3-jsonschema against docs/protocol.schema.json; 0 = all conform.
int schema_violations(const std::vector<std::string> &lines, const std::string &file)
{
	{
		std::ofstream out(file);
		for (const std::string &l : lines)
			out << l << "\n";
	}
	const std::string command = "python3 -c 'import json, sys, jsonschema\n"
				    "schema = json.load(open(sys.argv[1]))\n"
				    "v = jsonschema.Draft202012Validator(schema)\n"
				    "bad = 0\n"
				    "for n, line in enumerate(open(sys.argv[2])):\n"
				    "    for e in v.iter_errors(json.loads(line)):\n"
				    "        bad += 1; print(n, e.message)\n"
				    "sys.exit(1 if bad else 0)' " HANDTRACK_SOURCE_DIR
				    "/docs/protocol.schema.json " +
				    file;
	return std::system(command.c_str());
}

bool have_jsonschema()
{
	return std::system("python3 -c 'import jsonschema' 2>/dev/null") == 0;
}

} // namespace

TEST_F(DaemonTest, ReportsConformToTheSchema)
{
	if (!have_jsonschema())
		GTEST_SKIP() << "python3-jsonschema is not installed";
	auto d = start({"--source", "synthetic:occlusion", "--fast", "--no-drop", "--frames", "60",
			"--wait-clients", "1"});
	Client c(socket_); // everything it receives, the greeting included, is checked
	ASSERT_TRUE(c.connected()) << c.error();
	ASSERT_TRUE(c.send("?POLL;"));
	ASSERT_TRUE(c.send("?STATUS;"));
	ASSERT_TRUE(c.send("?BAD;"));
	ASSERT_TRUE(c.send("?WATCH={\"enable\":true}"));
	const std::vector<std::string> lines = c.rest();
	EXPECT_EQ(d->wait(), 0) << d->log();
	ASSERT_GE(hands_of(lines).size(), 60u);
	EXPECT_EQ(schema_violations(lines, dir_.path() + "/lines.jsonl"), 0);
	// Every class the daemon sent was there: VERSION, ERROR (poll, bad), STATUS, HANDS.
	std::map<std::string, int> classes;
	for (const std::string &l : lines)
		++classes[json::parse(l)["class"].get<std::string>()];
	EXPECT_EQ(classes["VERSION"], 1);
	EXPECT_EQ(classes["ERROR"], 2);
	EXPECT_EQ(classes["STATUS"], 1);
}

TEST_F(DaemonTest, LearningModeSaysWhenAHandIsReacquired)
{
	// The wristband scene: the right hand leaves the frame and comes back on the
	// far side of a skin-coloured ball; in DTL its features find it again.
	// 140 of its 200 frames: the hand is back by frame 122, and under
	// ThreadSanitizer every frame counts.
	auto d = start({"--source", "synthetic:wristband", "--fast", "--no-drop", "--mode", "DTL",
			"--frames", "140", "--wait-clients", "1"});
	Client c(socket_);
	ASSERT_TRUE(c.connected()) << c.error();
	ASSERT_TRUE(c.send("?WATCH={\"enable\":true}"));
	const std::vector<std::string> lines = c.rest();
	EXPECT_EQ(d->wait(), 0) << d->log();
	const std::vector<json> reports = hands_of(lines);
	ASSERT_EQ(reports.size(), 140u);
	int reacquired = 0;
	for (const json &r : reports) {
		EXPECT_EQ(r["mode"], "DTL");
		reacquired += r["right"].value("event", "") == "reacquired";
	}
	EXPECT_GE(reacquired, 1);
	if (have_jsonschema()) {
		EXPECT_EQ(schema_violations(lines, dir_.path() + "/dtl.jsonl"), 0);
	}
}
