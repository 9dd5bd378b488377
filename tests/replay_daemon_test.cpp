// handtrackd --record and --source replay: end to end, through the real binary and socket.
#include "daemon_harness.hpp"

#include "handtrack/recording.hpp"
#include "handtrack/synthetic_scene.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <regex>

using namespace handtrack;
using namespace handtrack::test;
namespace fs = std::filesystem;

namespace
{

class ReplayDaemonTest : public DaemonFixture
{
protected:
	void SetUp() override
	{
		DaemonFixture::SetUp();
		recording_ = dir_.path() + "/r.htrec";
	}

	// Runs a daemon with args to its end and returns every line one watching client got.
	std::vector<std::string> run(std::vector<std::string> args, int expect_exit = 0)
	{
		args.insert(args.end(), {"--wait-clients", "1"});
		Daemon d(socket_, args, next_log());
		EXPECT_TRUE(d.wait_ready()) << d.log();
		Client c(socket_);
		EXPECT_TRUE(c.connected()) << c.error();
		EXPECT_TRUE(c.send("?WATCH={\"enable\":true}"));
		std::vector<std::string> lines = c.rest();
		EXPECT_EQ(d.wait(), expect_exit) << d.log();
		log_ = d.log();
		return lines;
	}

	// A recording of n frames of the basic scene, stamped 0.1 s apart from 5 s, written here
	// so that the stamps are known.
	void write_scene(int n)
	{
		SyntheticScene scene("basic");
		RecordingHeader h;
		h.size = scene.size();
		h.fps = 10.0;
		std::string error;
		auto w = RecordingWriter::create(recording_, h, &error);
		ASSERT_TRUE(w) << error;
		cv::Mat image;
		SceneTruth truth;
		for (int i = 0; i < n; ++i) {
			scene.render(i, image, truth);
			RecordedFrame f;
			f.sequence = i;
			f.t_capture_ns = 5000000000 + std::int64_t(i) * 100000000;
			ASSERT_TRUE(w->write(image, f, &error)) << error;
		}
		ASSERT_TRUE(w->finish(0, &error)) << error;
	}

	std::string recording_, log_;
};

std::vector<std::string> without_publish_times(std::vector<std::string> lines)
{
	static const std::regex publish(",\"t_publish_ns\":[0-9]+");
	for (std::string &l : lines)
		l = std::regex_replace(l, publish, "");
	return lines;
}

} // namespace

TEST_F(ReplayDaemonTest, ReplayGivesTheRecordedRunsReportsByteForByte)
{
	for (const std::string mode : {"T", "DTL"}) {
		SCOPED_TRACE(mode);
		const std::vector<std::string> live =
			run({"--source", "synthetic:basic", "--frames", "40", "--no-drop", "--fast",
			     "--mode", mode, "--record", recording_});
		EXPECT_NE(log_.find("40 frames recorded to " + recording_ + ", 0 left out"),
			  std::string::npos)
			<< log_;
		const std::vector<std::string> replayed =
			run({"--source", "replay:" + recording_, "--fast", "--mode", mode});
		ASSERT_EQ(hands_of(live).size(), 40u);
		EXPECT_EQ(without_publish_times(replayed), without_publish_times(live));
	}
}

TEST_F(ReplayDaemonTest, ReplayIsPacedToTheRecordedStampsAndReportsThem)
{
	write_scene(10);
	const std::vector<json> reports = hands_of(run({"--source", "replay:" + recording_}));
	ASSERT_EQ(reports.size(), 10u);
	for (int i = 0; i < 10; ++i) {
		EXPECT_EQ(reports[i]["frame"], i);
		EXPECT_EQ(reports[i]["t_capture_ns"], 5000000000 + std::int64_t(i) * 100000000);
	}
	// Frame 9 is due 0.4 s after frame 5; replayed as fast as it can go, the span would be
	// four frames' tracking. From frame 5 on: the first frames also carry the tracker's
	// start-up (far longer under the sanitizers, and longer still when another test shares
	// the two cores: under AddressSanitizer with ctest -j2, frame 2 was once published
	// 73 ms after it was due), which only shortens the span between publish times, and
	// the frames after catch up; tracking time varies by a few milliseconds a frame after.
	const std::int64_t span = reports[9]["t_publish_ns"].get<std::int64_t>() -
				  reports[5]["t_publish_ns"].get<std::int64_t>();
	EXPECT_GT(span, 350000000) << span;
}

TEST_F(ReplayDaemonTest, ACorruptRecordIsCountedAndSkipped)
{
	write_scene(6);
	{
		std::fstream f(recording_, std::ios::in | std::ios::out | std::ios::binary);
		f.seekp(64 + 2 * (40 + 640 * 480 * 3) + 40 + 1000); // a pixel of record 2
		f.put('\x55');
	}
	const std::vector<json> reports =
		hands_of(run({"--source", "replay:" + recording_, "--fast"}));
	ASSERT_EQ(reports.size(), 5u);
	std::vector<std::int64_t> stamps;
	for (const json &r : reports)
		stamps.push_back(r["t_capture_ns"]);
	EXPECT_EQ(stamps, (std::vector<std::int64_t>{5000000000, 5100000000, 5300000000, 5400000000,
						     5500000000}));
	EXPECT_NE(log_.find(", 1 corrupt,"), std::string::npos) << log_;
}

TEST_F(ReplayDaemonTest, ATruncatedRecordingEndsTheStreamWithItsMessage)
{
	write_scene(4);
	fs::resize_file(recording_, 64 + 2 * (40 + 640 * 480 * 3) + 100);
	const std::vector<json> reports =
		hands_of(run({"--source", "replay:" + recording_, "--fast"}, 1));
	EXPECT_EQ(reports.size(), 2u);
	EXPECT_NE(log_.find(recording_ + ": truncated: the file ends inside record 2 (" +
			    recording_ + " at offset 1843344), 60 of its 921600 pixel bytes"),
		  std::string::npos)
		<< log_;
}

TEST_F(ReplayDaemonTest, AFileThatIsNoRecordingIsRefusedAtStart)
{
	{
		std::ofstream f(recording_);
		f << "not a recording\n";
	}
	Daemon d(socket_, {"--source", "replay:" + recording_}, dir_.path() + "/bad.log");
	EXPECT_EQ(d.wait(), 1);
	EXPECT_NE(d.log().find("--source replay:" + recording_ + ": replay source: " + recording_ +
			       ": not a handtrack recording (bad magic at offset 0)"),
		  std::string::npos)
		<< d.log();
}

TEST_F(ReplayDaemonTest, SigtermWhileRecordingLeavesACompleteRecording)
{
	Daemon d(socket_, {"--source", "synthetic:basic", "--loop", "--record", recording_},
		 dir_.path() + "/term.log");
	ASSERT_TRUE(d.wait_ready()) << d.log();
	Client c(socket_);
	ASSERT_TRUE(c.send("?WATCH={\"enable\":true}"));
	for (int i = 0; i < 5; ++i)
		ASSERT_TRUE(c.next_of("HANDS")) << d.log();
	d.signal(SIGTERM);
	ASSERT_EQ(d.wait(), 0) << d.log();
	std::smatch m;
	const std::string log = d.log();
	ASSERT_TRUE(std::regex_search(log, m, std::regex("([0-9]+) frames recorded to"))) << log;
	const int recorded = std::stoi(m[1]);
	EXPECT_GE(recorded, 5);
	std::string error;
	auto r = RecordingReader::open(recording_, &error);
	ASSERT_TRUE(r) << error;
	cv::Mat image;
	RecordedFrame f;
	std::int64_t previous_stamp = 0;
	for (int i = 0; i < recorded; ++i) {
		ASSERT_EQ(r->next(image, f, &error), RecordingReader::Next::Frame) << error;
		EXPECT_EQ(f.sequence, i);
		EXPECT_GT(f.t_capture_ns, previous_stamp);
		EXPECT_FALSE(f.t_device_ns); // a scene has no device clock
		previous_stamp = f.t_capture_ns;
	}
	EXPECT_EQ(r->next(image, f, &error), RecordingReader::Next::End) << error;
}
