// Deployment profiles: the shipped file read back value by value, and each kind of
// mistake in a profiles file named in its error.
#include "handtrack/profile.hpp"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <unistd.h>

namespace fs = std::filesystem;
using namespace handtrack;

namespace
{

TEST(Profile, TheShippedFileHasTheThreeBoardClasses)
{
	std::vector<Profile> all;
	std::string error;
	ASSERT_TRUE(load_profiles(std::string(HANDTRACK_SOURCE_DIR) + "/profiles/profiles.json",
				  all, &error))
		<< error;
	ASSERT_EQ(all.size(), 3u);
	Profile mid;
	ASSERT_TRUE(find_profile(std::string(HANDTRACK_SOURCE_DIR) + "/profiles/profiles.json",
				 "phone-mid", mid, &error))
		<< error;
	EXPECT_EQ(mid.size, cv::Size(640, 480));
	EXPECT_EQ(mid.fps, 30.0);
	EXPECT_EQ(mid.memory_mb, 48);
	EXPECT_EQ(mid.mode, Mode::DTL);
	EXPECT_EQ(mid.ring_slots, 4);
	EXPECT_EQ(mid.threads, 2);
	EXPECT_FALSE(mid.board.empty());
	for (const Profile &p : all)
		EXPECT_TRUE(p.name == "phone-low" || p.name == "phone-mid" ||
			    p.name == "board-high")
			<< p.name;
}

TEST(Profile, ParsesSizes)
{
	cv::Size s;
	EXPECT_TRUE(parse_size("320x240", s));
	EXPECT_EQ(s, cv::Size(320, 240));
	EXPECT_FALSE(parse_size("320X240", s));
	EXPECT_FALSE(parse_size("320x", s));
	EXPECT_FALSE(parse_size("320x240x3", s));
	EXPECT_FALSE(parse_size("8x8", s)); // below 16
	EXPECT_FALSE(parse_size("", s));
}

class ProfileFile : public ::testing::Test
{
protected:
	void SetUp() override
	{
		path_ = (fs::temp_directory_path() /
			 ("profiles_" + std::to_string(::getpid()) + ".json"))
				.string();
	}
	void TearDown() override { std::remove(path_.c_str()); }
	std::string load(const std::string &text)
	{
		std::ofstream(path_) << text;
		std::vector<Profile> all;
		std::string error;
		EXPECT_FALSE(load_profiles(path_, all, &error));
		return error;
	}
	std::string path_;
};

constexpr const char *kGood = R"("board": "b", "size": "320x240", "fps": 30, "memory_mb": 40,
	"mode": "T", "ring_slots": 3, "threads": 2)";

TEST_F(ProfileFile, NamesTheProfileAndTheKeyThatIsWrong)
{
	std::string e = load(R"({"version": 1, "profiles": {"p": {"board": "b"}}})");
	EXPECT_NE(e.find("profile \"p\": missing \"size\""), std::string::npos) << e;
	e = load(std::string(R"({"version": 1, "profiles": {"p": {)") + kGood +
		 R"(, "fps": "fast"}}})");
	// A duplicate key: nlohmann keeps the last, so fps is the string.
	EXPECT_NE(e.find("\"fps\" must be an integer"), std::string::npos) << e;
	e = load(R"({"version": 1, "profiles": {"p": {"board": "b", "size": "big", "fps": 30,
		"memory_mb": 40, "mode": "T", "ring_slots": 3, "threads": 2}}})");
	EXPECT_NE(e.find("\"size\" is \"big\""), std::string::npos) << e;
	e = load(R"({"version": 1, "profiles": {"p": {"board": "b", "size": "320x240", "fps": 30,
		"memory_mb": 40, "mode": "T", "ring_slots": 1, "threads": 2}}})");
	EXPECT_NE(e.find("\"ring_slots\" is 1; allowed 2..64"), std::string::npos) << e;
	e = load(R"({"version": 1, "profiles": {"p": {"board": "b", "size": "320x240", "fps": 30,
		"memory_mb": 40, "mode": "TL", "ring_slots": 3, "threads": 2}}})");
	EXPECT_NE(e.find("\"mode\""), std::string::npos) << e;
	EXPECT_NE(e.find("TL"), std::string::npos) << e;
}

TEST_F(ProfileFile, NamesABadParameterInItsSetList)
{
	const std::string head = std::string(R"({"version": 1, "profiles": {"p": {)") + kGood;
	std::string e = load(head + R"(, "set": ["skin.threshold=999"]}}})");
	EXPECT_NE(e.find("profile \"p\": \"set\": "), std::string::npos) << e;
	EXPECT_NE(e.find("skin.threshold"), std::string::npos) << e;
	EXPECT_NE(e.find("[0, 254]"), std::string::npos) << e;
	e = load(head + R"(, "set": ["face.nope=1"]}}})");
	EXPECT_NE(e.find("face.nope"), std::string::npos) << e;
	e = load(head + R"(, "set": ["skin.threshold"]}}})");
	EXPECT_NE(e.find("not KEY=VALUE"), std::string::npos) << e;
	e = load(head + R"(, "set": "skin.threshold=90"}}})");
	EXPECT_NE(e.find("must be an array"), std::string::npos) << e;
}

TEST_F(ProfileFile, RejectsAFileThatIsNotAProfileList)
{
	EXPECT_NE(load("{").find("not valid JSON"), std::string::npos);
	EXPECT_NE(load(R"({"version": 2, "profiles": {}})").find("\"version\" must be 1"),
		  std::string::npos);
	EXPECT_NE(load(R"({"version": 1, "profiles": {}})").find("at least one"),
		  std::string::npos);
	std::vector<Profile> all;
	std::string error;
	EXPECT_FALSE(load_profiles("/nonexistent/profiles.json", all, &error));
	EXPECT_NE(error.find("/nonexistent/profiles.json"), std::string::npos) << error;
}

} // namespace
