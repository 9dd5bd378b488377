// The hand/non-hand patch set: the split hash against published FNV-1a values, and on the
// shared data (skipped when absent) its counts, split, boxes and determinism, checked against
// what the test reads from the label files itself.
#include "handtrack/patch_dataset.hpp"

#include "daemon_harness.hpp"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>
#include <set>
#include <sstream>

using namespace handtrack;
namespace fs = std::filesystem;

using handtrack::test::data_dir;
using handtrack::test::emulated;
using handtrack::test::TempDir;

namespace
{

// The FNV-1a 32-bit test vectors of the reference implementation (isthe.com/chongo/tech/comp/
// fnv): "" -> 0x811c9dc5, "a" -> 0xe40c292c, "foobar" -> 0xbf9cf968; and two source keys
// hashed with python3 in the shell.
TEST(PatchDatasetSplit, HashIsFnv1a32)
{
	EXPECT_EQ(source_hash(""), 0x811c9dc5u);
	EXPECT_EQ(source_hash("a"), 0xe40c292cu);
	EXPECT_EQ(source_hash("foobar"), 0xbf9cf968u);
	EXPECT_EQ(source_hash("asl_letters/A0_jpg"), 2660803671u);
	EXPECT_EQ(source_hash("asl_letters/A1_jpg"), 2288184900u);
}

TEST(PatchDatasetSplit, TestWhenHashIsAMultipleOfFive)
{
	EXPECT_FALSE(is_test_source(""));                   // 2166136261 % 5 == 1
	EXPECT_TRUE(is_test_source("a"));                   // 3826002220 % 5 == 0
	EXPECT_FALSE(is_test_source("asl_letters/A0_jpg")); // 2660803671 % 5 == 1
	EXPECT_TRUE(is_test_source("asl_letters/A1_jpg"));  // 2288184900 % 5 == 0
}

TEST(PatchDatasetSplit, MissingHandsFolderIsAnError)
{
	TempDir dir;
	ASSERT_FALSE(dir.path().empty());
	fs::create_directories(fs::path(dir.path()) / "negatives");
	PatchSet set;
	set.samples.push_back({});
	std::string error;
	EXPECT_FALSE(build_patch_set(dir.path(), set, &error));
	EXPECT_NE(error.find((fs::path(dir.path()) / "hands").string()), std::string::npos)
		<< error;
	EXPECT_TRUE(set.samples.empty());
}

// The hand boxes of one asl_letters image as the test reads them: YOLO lines, normalised.
struct LabelledImage {
	cv::Size size;
	std::vector<cv::Rect> hands; // clipped, those of at least 12 px kept
	int lines = 0;
};

// What the test works out from the files, without the code under test.
struct Expected {
	std::map<fs::path, LabelledImage> asl; // by image path
	int hand_boxes = 0;                    // asl boxes kept
	int digit_images = 0;
	std::map<fs::path, cv::Size> sizes; // every image the set may use
};

bool is_image(const fs::path &p)
{
	const std::string e = p.extension().string();
	return e == ".jpg" || e == ".JPG" || e == ".jpeg" || e == ".png" || e == ".PNG";
}

Expected read_expected(const fs::path &data)
{
	Expected e;
	for (const char *split : {"train", "valid", "test"}) {
		const fs::path dir = data / "hands/asl_letters" / split;
		for (const auto &entry : fs::directory_iterator(dir / "images")) {
			LabelledImage li;
			li.size = cv::imread(entry.path().string()).size();
			std::ifstream in(dir / "labels" / (entry.path().stem().string() + ".txt"));
			std::string line;
			while (std::getline(in, line)) {
				std::istringstream f(line);
				int cls;
				double cx, cy, w, h;
				if (!(f >> cls >> cx >> cy >> w >> h))
					continue;
				++li.lines;
				// Corners rounded to the nearest pixel, then clipped.
				const int x0 =
					std::max(0, int(std::lround((cx - w / 2) * li.size.width)));
				const int x1 =
					std::min(li.size.width,
						 int(std::lround((cx + w / 2) * li.size.width)));
				const int y0 = std::max(
					0, int(std::lround((cy - h / 2) * li.size.height)));
				const int y1 =
					std::min(li.size.height,
						 int(std::lround((cy + h / 2) * li.size.height)));
				if (x1 - x0 >= 12 && y1 - y0 >= 12) {
					li.hands.emplace_back(cv::Point(x0, y0), cv::Point(x1, y1));
					++e.hand_boxes;
				}
			}
			e.sizes[entry.path()] = li.size;
			e.asl[entry.path()] = li;
		}
	}
	for (const auto &entry : fs::recursive_directory_iterator(data / "hands/sign_digits"))
		if (entry.is_regular_file() && is_image(entry.path())) {
			++e.digit_images;
			e.sizes[entry.path()] = cv::imread(entry.path().string()).size();
		}
	for (const auto &entry : fs::directory_iterator(data / "negatives"))
		if (is_image(entry.path()))
			e.sizes[entry.path()] = cv::imread(entry.path().string()).size();
	// The face video: its frame size as the decoder reports it.
	const fs::path video = data / "videos/Megamind.avi";
	if (fs::exists(video)) {
		cv::VideoCapture capture(video.string());
		e.sizes[video] = cv::Size(int(capture.get(cv::CAP_PROP_FRAME_WIDTH)),
					  int(capture.get(cv::CAP_PROP_FRAME_HEIGHT)));
	}
	return e;
}

double covered_by(const cv::Rect &box, const std::vector<cv::Rect> &hands)
{
	double covered = 0;
	for (const cv::Rect &h : hands)
		covered += (box & h).area();
	return covered / box.area();
}

bool same_samples(const PatchSample &a, const PatchSample &b, const fs::path &root_a,
		  const fs::path &root_b)
{
	return a.image.lexically_relative(root_a) == b.image.lexically_relative(root_b) &&
	       a.source == b.source && a.box == b.box && a.kind == b.kind && a.test == b.test;
}

// The set is built once for all tests on the real data (about 40 s).
class PatchDatasetReal : public ::testing::Test
{
protected:
	static void SetUpTestSuite()
	{
		data_ = data_dir();
		if (!fs::is_directory(data_ / "hands") || !fs::is_directory(data_ / "negatives"))
			return;
		// Under emulation the build alone (every image decoded, the face cascade on each)
		// would take about half an hour, and every count below is one of the whole data.
		if (emulated())
			return;
		const auto start = std::chrono::steady_clock::now();
		set_.emplace();
		built_ = build_patch_set(data_, *set_, &error_,
					 [](double f) { progress_.push_back(f); });
		seconds_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
				   .count();
		expected_ = read_expected(data_);
	}
	static void TearDownTestSuite()
	{
		set_.reset();
		expected_ = {};
	}
	void SetUp() override
	{
		if (!set_ && emulated())
			GTEST_SKIP() << "under emulation: the whole data set takes too long";
		if (!set_)
			GTEST_SKIP() << "shared data not found at " << data_
				     << " (needs hands/ and negatives/); set HANDTRACK_DATA";
		ASSERT_TRUE(built_) << error_;
	}

	static inline fs::path data_;
	static inline std::optional<PatchSet> set_;
	static inline Expected expected_;
	static inline bool built_ = false;
	static inline std::string error_;
	static inline double seconds_ = 0;
	static inline std::vector<double> progress_;
};

TEST_F(PatchDatasetReal, PositivesAreTheAslBoxesAndTheDigitImages)
{
	// README: 1,728 asl_letters images with one box each, 2,062 sign_digits images.
	EXPECT_EQ(expected_.asl.size(), 1728u);
	EXPECT_EQ(expected_.digit_images, 2062);
	const int hands = set_->count(false, PatchKind::Hand) + set_->count(true, PatchKind::Hand);
	EXPECT_EQ(hands, expected_.hand_boxes + 2062);
	// Per image, too: each asl image has exactly its kept label boxes as positives.
	std::map<fs::path, int> per_image;
	for (const PatchSample &s : set_->samples)
		if (s.hand())
			++per_image[s.image];
	for (const auto &[path, li] : expected_.asl)
		EXPECT_EQ(per_image[path], int(li.hands.size())) << path;
	std::cout << "patch set: " << set_->samples.size() << " samples in " << seconds_ << " s\n";
	for (bool test : {false, true})
		for (PatchKind k :
		     {PatchKind::Hand, PatchKind::Face, PatchKind::Skin, PatchKind::Clutter})
			std::cout << "  " << (test ? "test  " : "train ") << to_string(k) << " "
				  << set_->count(test, k) << "\n";
}

TEST_F(PatchDatasetReal, CountsAddUp)
{
	int total = 0;
	for (bool test : {false, true})
		for (PatchKind k :
		     {PatchKind::Hand, PatchKind::Face, PatchKind::Skin, PatchKind::Clutter})
			total += set_->count(test, k);
	EXPECT_EQ(total, int(set_->samples.size()));
	// The negatives the classifier needs are there in both splits.
	for (bool test : {false, true}) {
		EXPECT_GT(set_->count(test, PatchKind::Skin), 100) << test;
		EXPECT_GT(set_->count(test, PatchKind::Clutter), 500) << test;
	}
}

TEST_F(PatchDatasetReal, NoSourceInBothSplits)
{
	std::map<std::string, std::set<bool>> splits;
	// The photograph's own name, worked out here: augmented copies share it, in whichever
	// Roboflow folder they are.
	std::map<std::string, std::set<bool>> photographs;
	int test = 0;
	for (const PatchSample &s : set_->samples) {
		splits[s.source].insert(s.test);
		EXPECT_EQ(s.test, is_test_source(s.source)) << s.source;
		test += s.test;
		const std::string name = s.image.filename().string();
		if (const size_t rf = name.find(".rf."); rf != std::string::npos)
			photographs[name.substr(0, rf)].insert(s.test);
	}
	for (const auto &[source, flags] : splits)
		EXPECT_EQ(flags.size(), 1u) << source;
	for (const auto &[name, flags] : photographs)
		EXPECT_EQ(flags.size(), 1u) << name;
	// 720 asl_letters photographs (1,512 / 3 + 144 + 72).
	EXPECT_EQ(photographs.size(), 720u);
	// About a fifth held out.
	const double fraction = double(test) / set_->samples.size();
	EXPECT_GT(fraction, 0.12);
	EXPECT_LT(fraction, 0.28);
}

TEST_F(PatchDatasetReal, NothingFromEvalAndEveryBoxInsideItsImage)
{
	for (const PatchSample &s : set_->samples) {
		const fs::path rel = s.image.lexically_relative(data_);
		const std::string top = rel.begin()->string();
		EXPECT_TRUE(top == "hands" || top == "negatives" ||
			    (top == "videos" && s.kind == PatchKind::Face && s.frame >= 0))
			<< s.image;
		const auto size = expected_.sizes.find(s.image);
		ASSERT_NE(size, expected_.sizes.end()) << s.image;
		EXPECT_TRUE(s.box.width > 0 && s.box.height > 0 && s.box.x >= 0 && s.box.y >= 0 &&
			    s.box.x + s.box.width <= size->second.width &&
			    s.box.y + s.box.height <= size->second.height)
			<< s.image << " " << s.box;
	}
}

TEST_F(PatchDatasetReal, NegativesOverlapHandBoxesLessThanAFifth)
{
	int checked = 0;
	for (const PatchSample &s : set_->samples) {
		if (s.hand())
			continue;
		const auto labelled = expected_.asl.find(s.image);
		if (labelled == expected_.asl.end())
			continue; // negatives/: no hands
		EXPECT_LT(covered_by(s.box, labelled->second.hands), 0.2)
			<< s.image << " " << to_string(s.kind) << " " << s.box;
		++checked;
	}
	EXPECT_GT(checked, 1000);
}

TEST_F(PatchDatasetReal, ProgressRisesToOne)
{
	ASSERT_FALSE(progress_.empty());
	EXPECT_TRUE(std::is_sorted(progress_.begin(), progress_.end()));
	EXPECT_GT(progress_.front(), 0.0);
	EXPECT_DOUBLE_EQ(progress_.back(), 1.0);
}

// Built twice from a copy of a few files (symbolic links), the set is the same, and it is what
// the full build gave for those files: a sample depends only on its own image, not on which
// others were read before it.
TEST_F(PatchDatasetReal, DeterministicAndIndependentOfTheOtherFiles)
{
	TempDir dir;
	ASSERT_FALSE(dir.path().empty());
	std::set<fs::path> chosen;
	const auto link = [&](const fs::path &file) {
		const fs::path to = fs::path(dir.path()) / file.lexically_relative(data_);
		fs::create_directories(to.parent_path());
		fs::create_symlink(fs::absolute(file), to);
		chosen.insert(file.lexically_relative(data_));
	};
	int i = 0;
	for (const auto &[path, li] : expected_.asl)
		if (i++ % 60 == 0) {
			link(path);
			const fs::path label = path.parent_path().parent_path() / "labels" /
					       (path.stem().string() + ".txt");
			link(label);
		}
	for (char d = '0'; d <= '9'; ++d) {
		std::vector<fs::path> files;
		for (const auto &e :
		     fs::directory_iterator(data_ / "hands/sign_digits" / std::string(1, d)))
			files.push_back(e.path());
		std::sort(files.begin(), files.end());
		link(files.front());
		link(files.back());
	}
	for (const char *name : {"baboon.jpg", "fruits.jpg", "leuvenA.jpg"})
		link(data_ / "negatives" / name);
	for (const char *split : {"train", "valid", "test"})
		fs::create_directories(fs::path(dir.path()) / "hands/asl_letters" / split /
				       "images");

	PatchSet first, second;
	std::string error;
	ASSERT_TRUE(build_patch_set(dir.path(), first, &error)) << error;
	ASSERT_TRUE(build_patch_set(dir.path(), second, &error)) << error;
	ASSERT_EQ(first.samples.size(), second.samples.size());
	for (size_t k = 0; k < first.samples.size(); ++k)
		EXPECT_TRUE(
			same_samples(first.samples[k], second.samples[k], dir.path(), dir.path()))
			<< k;

	std::vector<const PatchSample *> full;
	for (const PatchSample &s : set_->samples)
		if (chosen.count(s.image.lexically_relative(data_)))
			full.push_back(&s);
	ASSERT_EQ(full.size(), first.samples.size());
	for (size_t k = 0; k < full.size(); ++k)
		EXPECT_TRUE(same_samples(*full[k], first.samples[k], data_, dir.path()))
			<< full[k]->image << " " << full[k]->box << " vs " << first.samples[k].box;
	EXPECT_GT(first.samples.size(), 100u);
}

} // namespace

TEST_F(PatchDatasetReal, VideoFacesReadBackAsTheirDecodedFrame)
{
	// The frames of the face video, decoded in order independently of VideoFrames.
	std::vector<const PatchSample *> faces;
	for (const PatchSample &s : set_->samples)
		if (s.frame >= 0)
			faces.push_back(&s);
	if (faces.empty())
		GTEST_SKIP() << "no face video under " << data_;
	EXPECT_GT(set_->count(false, PatchKind::Face) + set_->count(true, PatchKind::Face), 50);
	const PatchSample &last = *faces.back();
	cv::VideoCapture capture(last.image.string());
	cv::Mat frame, expected_first, expected_last;
	for (int i = 0; i <= last.frame && capture.read(frame); ++i) {
		if (i == faces.front()->frame)
			frame.copyTo(expected_first);
		if (i == last.frame)
			frame.copyTo(expected_last);
	}
	VideoFrames videos;
	cv::Mat got;
	std::string error;
	ASSERT_TRUE(read_sample_image(*faces.front(), videos, got, &error)) << error;
	EXPECT_EQ(cv::norm(got, expected_first, cv::NORM_INF), 0.0);
	ASSERT_TRUE(read_sample_image(last, videos, got, &error)) << error;
	EXPECT_EQ(cv::norm(got, expected_last, cv::NORM_INF), 0.0);
	// Backwards reopens the video.
	ASSERT_TRUE(read_sample_image(*faces.front(), videos, got, &error)) << error;
	EXPECT_EQ(cv::norm(got, expected_first, cv::NORM_INF), 0.0);
}
