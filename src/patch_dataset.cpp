#include "handtrack/patch_dataset.hpp"

#include "handtrack/config.hpp"
#include "handtrack/hand_features.hpp"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/objdetect.hpp>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <random>
#include <sstream>
#include <tuple>

namespace fs = std::filesystem;

namespace handtrack
{

namespace
{

// Roboflow's boxes are never this small here (the smallest is ~56 px); a box this small would
// be a labelling slip, and a 40x30 patch from it would be mostly upsampling blur.
constexpr int kMinHandSide = 12;
// A negative may touch a hand box (a forearm running into it), but not hold a fifth of a hand.
constexpr double kMaxHandOverlap = 0.2;

// Haar settings: stricter than the tracker's (3 neighbours) because here a false "face" on a
// fist would be a hand labelled non-hand. The cascade runs at half size (its 24 px window is
// then a 48 px face, an eighth of a 400 px photo): it is most of the set's build time, and at
// full size it found no more faces with eyes on the data.
constexpr double kFaceScaleFactor = 1.1;
constexpr int kFaceMinNeighbors = 5;
constexpr double kFaceDetectScale = 0.5;
// Face + neck: the tracker's skin cluster of a face usually runs down the neck.
constexpr double kFaceNeckHeight = 1.8;
// A face counts only with two eyes in its upper part: the asl_letters photographs show no
// faces at all, and every frontal-face hit there (41 at half size, 123 at full size) is
// furniture, floor or knuckles, none with two eyes; of the faces the cascade finds in
// Megamind.avi (animated, but faces), about two thirds pass.
constexpr int kFaceMinEyes = 2;
// videos/Megamind.avi (animated, 270 frames of faces, necks and bare shoulders): the one
// source of faces outside eval/. Every 3rd frame; blocks of 30 frames are one source.
const char *const kFaceVideo = "Megamind.avi";
constexpr int kVideoFaceStep = 3;
constexpr int kVideoSourceFrames = 30;
constexpr int kVideoMinFace = 48;
constexpr double kFaceEyeBand = 0.6; // of the face height, from the top
const char *const kEyeCascade = "haarcascade_eye.xml";

// Skin components below this fraction of the image are speckle, not regions the tracker
// would ask about.
constexpr double kSkinMinAreaFraction = 0.003;
constexpr int kSkinPerImage = 3;
constexpr int kSkinOpenSize = 5;
// The hand boxes, grown by this fraction of their size on each side, are cut out of the skin
// mask before the components are taken: a forearm then becomes its own component instead of
// one with the hand, and fingers sticking out of a loose box are cut off with it.
constexpr double kSkinHandMargin = 0.15;

// Random clutter boxes in the asl_letters photos: hand-sized, as the tracker's clusters are.
constexpr int kClutterPerHandImage = 2;
constexpr int kClutterMinSide = 40;
constexpr int kClutterMaxSide = 160;
constexpr double kClutterMinAspect = 0.6; // width / height
constexpr double kClutterMaxAspect = 1.6;
constexpr int kClutterAttempts = 50;
// negatives/: boxes at several scales, as fractions of the shorter image side.
constexpr int kClutterPerNegative = 40;
constexpr double kNegativeScales[] = {0.1, 0.2, 0.35, 0.5};
constexpr int kSkinPerNegative = 5;

// sign_digits: below this skin fraction the rule has failed on the photo (lighting), and the
// whole image is the better box.
constexpr double kDigitMinSkinFraction = 0.05;
// Skin components smaller than this fraction of a digit image are stray background pixels.
constexpr double kDigitMinComponentFraction = 0.01;
// The digit photos are 100x100 (three are 3024x3024): the asl opening would take fingertips
// off there, and the lit fingertips often fail the rule, hence a small margin.
constexpr int kDigitOpenSize = 3;
constexpr double kDigitMargin = 0.04;

// negatives/ files that show people with visible hands (README's "no hands" is not true for
// them): a grey hand crop labelled clutter would teach the classifier that hands are not
// hands.
const char *const kNegativesWithHands[] = {"basketball1.png", "basketball2.png"};

bool is_image_file(const fs::path &p)
{
	std::string ext = p.extension().string();
	std::transform(ext.begin(), ext.end(), ext.begin(),
		       [](unsigned char c) { return char(std::tolower(c)); });
	return ext == ".jpg" || ext == ".jpeg" || ext == ".png";
}

// Sorted, so that the sample order and the progress do not depend on the directory order.
bool list_images(const fs::path &dir, std::vector<fs::path> &out, std::string *error)
{
	std::error_code ec;
	fs::directory_iterator it(dir, ec);
	if (ec) {
		if (error)
			*error = "patch set: cannot list '" + dir.string() + "': " + ec.message();
		return false;
	}
	const size_t first = out.size();
	for (const fs::directory_entry &e : it)
		if (e.is_regular_file() && is_image_file(e.path()))
			out.push_back(e.path());
	std::sort(out.begin() + first, out.end());
	return true;
}

// Fraction of box covered by the hand boxes (summed, so an overlap of two hands counts twice:
// the safe side).
double hand_overlap(const cv::Rect &box, const std::vector<cv::Rect> &hands)
{
	if (box.area() <= 0)
		return 1.0;
	double covered = 0;
	for (const cv::Rect &h : hands)
		covered += (box & h).area();
	return covered / box.area();
}

// A negative holds no fifth of any hand either: a skin-coloured floor around a hand has a box
// far larger than the hand, so the overlap as a fraction of its own area would be small.
bool clear_of_hands(const cv::Rect &box, const std::vector<cv::Rect> &hands)
{
	if (hand_overlap(box, hands) >= kMaxHandOverlap)
		return false;
	for (const cv::Rect &h : hands)
		if ((box & h).area() >= kMaxHandOverlap * h.area())
			return false;
	return true;
}

cv::Rect grown(const cv::Rect &r, double margin, const cv::Rect &frame)
{
	const int dx = int(std::lround(r.width * margin));
	const int dy = int(std::lround(r.height * margin));
	return cv::Rect(r.x - dx, r.y - dy, r.width + 2 * dx, r.height + 2 * dy) & frame;
}

// Uniform in [lo, hi] from the engine's raw output: std::uniform_*_distribution are
// implementation-defined, and the set must come out the same with any standard library.
int draw_int(std::mt19937 &rng, int lo, int hi)
{
	return lo + int(rng() % std::uint32_t(hi - lo + 1));
}

double draw_unit(std::mt19937 &rng)
{
	return rng() / 4294967296.0;
}

cv::Rect random_box(std::mt19937 &rng, cv::Size image, int min_side, int max_side)
{
	const double aspect =
		kClutterMinAspect + draw_unit(rng) * (kClutterMaxAspect - kClutterMinAspect);
	// The side drawn is the geometric mean of width and height, so aspect does not change
	// the area.
	const int side = draw_int(rng, min_side, max_side);
	const int w = std::min(image.width, std::max(1, int(side * std::sqrt(aspect) + 0.5)));
	const int h = std::min(image.height, std::max(1, int(side / std::sqrt(aspect) + 0.5)));
	return {draw_int(rng, 0, image.width - w), draw_int(rng, 0, image.height - h), w, h};
}

struct Skin {
	cv::Mat mask, labels, stats, centroids;
	cv::Mat kernel = cv::getStructuringElement(cv::MORPH_ELLIPSE,
						   cv::Size(kSkinOpenSize, kSkinOpenSize));
	cv::Mat digit_kernel = cv::getStructuringElement(cv::MORPH_ELLIPSE,
							 cv::Size(kDigitOpenSize, kDigitOpenSize));
	// Bounding boxes of the opened skin rule's components with at least min_area pixels,
	// cut_out cleared first, largest first (ties by position, for determinism).
	std::vector<cv::Rect> components(const cv::Mat &bgr, int min_area, const cv::Mat &opening,
					 const std::vector<cv::Rect> &cut_out = {})
	{
		// The feature extractor's rule, so that "skin" means the same in both.
		skin_rule_mask(bgr, mask);
		cv::morphologyEx(mask, mask, cv::MORPH_OPEN, opening);
		for (const cv::Rect &r : cut_out)
			mask(r).setTo(0);
		const int n = cv::connectedComponentsWithStats(mask, labels, stats, centroids, 8);
		std::vector<std::pair<int, cv::Rect>> found;
		for (int i = 1; i < n; ++i) {
			const int area = stats.at<int>(i, cv::CC_STAT_AREA);
			if (area < min_area)
				continue;
			found.push_back({area, cv::Rect(stats.at<int>(i, cv::CC_STAT_LEFT),
							stats.at<int>(i, cv::CC_STAT_TOP),
							stats.at<int>(i, cv::CC_STAT_WIDTH),
							stats.at<int>(i, cv::CC_STAT_HEIGHT))});
		}
		std::sort(found.begin(), found.end(), [](const auto &a, const auto &b) {
			return std::tuple(-a.first, a.second.y, a.second.x) <
			       std::tuple(-b.first, b.second.y, b.second.x);
		});
		std::vector<cv::Rect> boxes;
		for (const auto &f : found)
			boxes.push_back(f.second);
		return boxes;
	}
};

bool read_image(const fs::path &path, cv::Mat &out, std::string *error)
{
	out = cv::imread(path.string(), cv::IMREAD_COLOR);
	if (out.empty()) {
		if (error)
			*error = "patch set: cannot read image '" + path.string() + "'";
		return false;
	}
	return true;
}

// YOLO lines "class cx cy w h", normalised: the boxes in pixels, clipped to the image, the
// tiny ones dropped.
bool read_hand_boxes(const fs::path &label, cv::Size image, std::vector<cv::Rect> &hands,
		     std::string *error)
{
	std::ifstream in(label);
	if (!in) {
		// Without its labels an image's hands would become negatives: not a default.
		if (error)
			*error = "patch set: missing label file '" + label.string() + "'";
		return false;
	}
	const cv::Rect frame(0, 0, image.width, image.height);
	std::string line;
	for (int number = 1; std::getline(in, line); ++number) {
		if (line.find_first_not_of(" \t\r") == std::string::npos)
			continue;
		std::istringstream fields(line);
		int cls = 0;
		double cx = 0, cy = 0, w = 0, h = 0;
		std::string rest;
		if (!(fields >> cls >> cx >> cy >> w >> h) || (fields >> rest) || w <= 0 ||
		    h <= 0) {
			if (error)
				*error = "patch set: " + label.string() + ":" +
					 std::to_string(number) +
					 ": expected 'class cx cy w h' (normalised, w and h > 0)";
			return false;
		}
		const int x0 = int(std::lround((cx - w / 2) * image.width));
		const int y0 = int(std::lround((cy - h / 2) * image.height));
		const int x1 = int(std::lround((cx + w / 2) * image.width));
		const int y1 = int(std::lround((cy + h / 2) * image.height));
		const cv::Rect box = cv::Rect(x0, y0, x1 - x0, y1 - y0) & frame;
		if (box.width >= kMinHandSide && box.height >= kMinHandSide)
			hands.push_back(box);
	}
	return true;
}

// The part before Roboflow's ".rf.<hash>": the same for the augmented copies of a photograph,
// and for that photograph in whichever of train/valid/test Roboflow put it.
std::string asl_source(const fs::path &image)
{
	const std::string name = image.filename().string();
	const size_t rf = name.find(".rf.");
	return "asl_letters/" +
	       (rf == std::string::npos ? image.stem().string() : name.substr(0, rf));
}

// OpenCV's sample images come in pairs of one scene (leuvenA/leuvenB, graf1/graf3,
// box/box_in_scene): one key per scene, so a pair is never split across train and test.
std::string negative_source(const fs::path &image)
{
	std::string stem = image.stem().string();
	const std::string in_scene = "_in_scene";
	if (stem.size() > in_scene.size() && stem.ends_with(in_scene))
		stem.resize(stem.size() - in_scene.size());
	while (stem.size() > 1 && std::isdigit((unsigned char)stem.back()))
		stem.pop_back();
	if (stem.size() > 1 && std::isupper((unsigned char)stem.back()) &&
	    std::islower((unsigned char)stem[stem.size() - 2]))
		stem.pop_back();
	return "negatives/" + stem;
}

struct Builder {
	explicit Builder(std::vector<PatchSample> &out) : samples(out) {}
	std::vector<PatchSample> &samples;
	Skin skin;
	cv::CascadeClassifier faces, eyes;
	cv::Mat image, grey, small;
	std::vector<cv::Rect> found_eyes;

	bool has_eyes(const cv::Rect &face)
	{
		const cv::Rect band(face.x, face.y, face.width, int(face.height * kFaceEyeBand));
		eyes.detectMultiScale(grey(band), found_eyes, 1.1, 3, 0,
				      cv::Size(face.width / 8, face.width / 8),
				      cv::Size(face.width / 2, face.width / 2));
		return int(found_eyes.size()) >= kFaceMinEyes;
	}

	void add(const fs::path &path, const std::string &source, const cv::Rect &box,
		 PatchKind kind)
	{
		samples.push_back({path, -1, source, box, kind, is_test_source(source)});
	}

	// The generator of one image: seeded from the image's own key, so its boxes do not
	// depend on which other images were read before it.
	static std::mt19937 rng_for(const std::string &image_key)
	{
		return std::mt19937(source_hash(image_key));
	}

	bool asl_image(const fs::path &path, const fs::path &label, const std::string &image_key,
		       std::string *error)
	{
		if (!read_image(path, image, error))
			return false;
		std::vector<cv::Rect> hands;
		if (!read_hand_boxes(label, image.size(), hands, error))
			return false;
		const std::string source = asl_source(path);
		const cv::Rect frame(0, 0, image.cols, image.rows);
		for (const cv::Rect &h : hands)
			add(path, source, h, PatchKind::Hand);

		cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
		cv::resize(grey, small, cv::Size(), kFaceDetectScale, kFaceDetectScale,
			   cv::INTER_AREA);
		std::vector<cv::Rect> found;
		faces.detectMultiScale(small, found, kFaceScaleFactor, kFaceMinNeighbors);
		for (const cv::Rect &at_scale : found) {
			const double inv = 1.0 / kFaceDetectScale;
			const cv::Rect f =
				cv::Rect(int(at_scale.x * inv), int(at_scale.y * inv),
					 int(at_scale.width * inv), int(at_scale.height * inv)) &
				frame;
			if (!clear_of_hands(f, hands) || !has_eyes(f))
				continue;
			add(path, source, f, PatchKind::Face);
			const cv::Rect neck =
				cv::Rect(f.x, f.y, f.width, int(f.height * kFaceNeckHeight)) &
				frame;
			if (neck != f && clear_of_hands(neck, hands))
				add(path, source, neck, PatchKind::Face);
		}

		const int min_area = int(kSkinMinAreaFraction * frame.area());
		std::vector<cv::Rect> cut_out;
		for (const cv::Rect &h : hands)
			cut_out.push_back(grown(h, kSkinHandMargin, frame));
		int kept = 0;
		for (const cv::Rect &c : skin.components(image, min_area, skin.kernel, cut_out)) {
			if (kept == kSkinPerImage)
				break;
			if (!clear_of_hands(c, hands))
				continue;
			add(path, source, c, PatchKind::Skin);
			++kept;
		}

		std::mt19937 rng = rng_for(image_key);
		const int max_side = std::min({kClutterMaxSide, image.cols, image.rows});
		for (int i = 0; i < kClutterPerHandImage; ++i) {
			for (int attempt = 0; attempt < kClutterAttempts; ++attempt) {
				const cv::Rect box =
					random_box(rng, image.size(), kClutterMinSide, max_side);
				if (hand_overlap(box, hands) == 0) {
					add(path, source, box, PatchKind::Clutter);
					break;
				}
			}
		}
		return true;
	}

	// Faces (with eyes) and face + neck, from every kVideoFaceStep-th frame of a video
	// of people. Nothing else: its hands (holding a glass) would be negatives.
	bool video_faces(const fs::path &path, std::string *error)
	{
		cv::VideoCapture capture(path.string(), cv::CAP_FFMPEG);
		if (!capture.isOpened()) {
			if (error)
				*error = "patch set: cannot open video '" + path.string() + "'";
			return false;
		}
		std::vector<cv::Rect> found;
		for (int index = 0; capture.read(image); ++index) {
			if (index % kVideoFaceStep != 0)
				continue;
			const cv::Rect frame(0, 0, image.cols, image.rows);
			// Frames of one shot are near copies: a block of them is one source.
			const std::string source = "videos/" + path.stem().string() + "/" +
						   std::to_string(index / kVideoSourceFrames);
			cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
			faces.detectMultiScale(grey, found, kFaceScaleFactor, kFaceMinNeighbors, 0,
					       cv::Size(kVideoMinFace, kVideoMinFace));
			for (const cv::Rect &f0 : found) {
				const cv::Rect f = f0 & frame;
				if (!has_eyes(f))
					continue;
				samples.push_back({path, index, source, f, PatchKind::Face,
						   is_test_source(source)});
				const cv::Rect neck = cv::Rect(f.x, f.y, f.width,
							       int(f.height * kFaceNeckHeight)) &
						      frame;
				if (neck != f)
					samples.push_back({path, index, source, neck,
							   PatchKind::Face,
							   is_test_source(source)});
			}
		}
		return true;
	}

	bool digit_image(const fs::path &path, const std::string &source, std::string *error)
	{
		if (!read_image(path, image, error))
			return false;
		const cv::Rect frame(0, 0, image.cols, image.rows);
		const int min_area = std::max(1, int(kDigitMinComponentFraction * frame.area()));
		cv::Rect tight;
		for (const cv::Rect &c : skin.components(image, min_area, skin.digit_kernel))
			tight = tight.area() == 0 ? c : (tight | c);
		const int skin_pixels = cv::countNonZero(skin.mask(tight.area() ? tight : frame));
		// Tight around the skin, as the tracker's clusters are: the plain background
		// around a small hand would otherwise be most of the patch.
		const bool use_tight = skin_pixels >= kDigitMinSkinFraction * frame.area() &&
				       tight.width >= kMinHandSide && tight.height >= kMinHandSide;
		add(path, source, use_tight ? grown(tight, kDigitMargin, frame) : frame,
		    PatchKind::Hand);
		return true;
	}

	bool negative_image(const fs::path &path, const std::string &image_key, std::string *error)
	{
		if (!read_image(path, image, error))
			return false;
		const std::string source = negative_source(path);
		const int min_area = int(kSkinMinAreaFraction * image.cols * image.rows);
		// No hands here: every component is a negative, the largest few.
		std::vector<cv::Rect> components = skin.components(image, min_area, skin.kernel);
		if (int(components.size()) > kSkinPerNegative)
			components.resize(kSkinPerNegative);
		for (const cv::Rect &c : components)
			add(path, source, c, PatchKind::Skin);
		std::mt19937 rng = rng_for(image_key);
		const int shorter = std::min(image.cols, image.rows);
		const int per_scale = kClutterPerNegative / int(std::size(kNegativeScales));
		for (double scale : kNegativeScales) {
			const int side = std::max(kMinHandSide, int(scale * shorter));
			for (int i = 0; i < per_scale; ++i)
				add(path, source,
				    random_box(rng, image.size(), side * 3 / 4, side * 5 / 4),
				    PatchKind::Clutter);
		}
		return true;
	}
};

bool require_directory(const fs::path &dir, std::string *error)
{
	std::error_code ec;
	if (fs::is_directory(dir, ec))
		return true;
	if (error)
		*error = "patch set: missing folder '" + dir.string() +
			 "' (the shared data, see ../shared/data/README.md)";
	return false;
}

} // namespace

std::string_view to_string(PatchKind k)
{
	switch (k) {
	case PatchKind::Hand:
		return "hand";
	case PatchKind::Face:
		return "face";
	case PatchKind::Skin:
		return "skin";
	case PatchKind::Clutter:
		return "clutter";
	}
	return "?";
}

int PatchSet::count(bool test, PatchKind kind) const
{
	return int(std::count_if(samples.begin(), samples.end(), [&](const PatchSample &s) {
		return s.test == test && s.kind == kind;
	}));
}

std::uint32_t source_hash(std::string_view source)
{
	std::uint32_t h = 2166136261u;
	for (unsigned char c : source) {
		h ^= c;
		h *= 16777619u;
	}
	return h;
}

bool is_test_source(std::string_view source)
{
	return source_hash(source) % 5 == 0;
}

bool VideoFrames::read(const fs::path &video, int frame, cv::Mat &out, std::string *error)
{
	// Decoding in order instead of seeking: seeking in a compressed video lands on
	// key frames, and which frame comes back would depend on the decoder.
	if (!capture_ || open_ != video || frame < next_) {
		capture_ = std::make_unique<cv::VideoCapture>(video.string(), cv::CAP_FFMPEG);
		open_ = video;
		next_ = 0;
		if (!capture_->isOpened()) {
			capture_.reset();
			if (error)
				*error = "cannot open video '" + video.string() + "'";
			return false;
		}
	}
	for (; next_ < frame; ++next_)
		if (!capture_->grab())
			break;
	if (next_ != frame || !capture_->read(out) || out.empty()) {
		capture_.reset();
		if (error)
			*error = "video '" + video.string() + "' has no frame " +
				 std::to_string(frame);
		return false;
	}
	++next_;
	return true;
}

bool read_sample_image(const PatchSample &s, VideoFrames &videos, cv::Mat &out, std::string *error)
{
	if (s.frame >= 0)
		return videos.read(s.image, s.frame, out, error);
	return read_image(s.image, out, error);
}

bool build_patch_set(const fs::path &data_dir, PatchSet &out, std::string *error,
		     const DatasetProgressFn &progress)
{
	out.samples.clear();
	const fs::path hands = data_dir / "hands";
	const fs::path asl = hands / "asl_letters";
	const fs::path digits = hands / "sign_digits";
	const fs::path negatives = data_dir / "negatives";
	for (const fs::path &dir : {hands, asl, digits, negatives})
		if (!require_directory(dir, error))
			return false;

	std::vector<fs::path> asl_images, digit_images, negative_images;
	for (const char *split : {"train", "valid", "test"})
		if (!require_directory(asl / split / "images", error) ||
		    !list_images(asl / split / "images", asl_images, error))
			return false;
	for (char d = '0'; d <= '9'; ++d)
		if (!require_directory(digits / std::string(1, d), error) ||
		    !list_images(digits / std::string(1, d), digit_images, error))
			return false;
	if (!list_images(negatives, negative_images, error))
		return false;
	std::erase_if(negative_images, [](const fs::path &p) {
		return std::find(std::begin(kNegativesWithHands), std::end(kNegativesWithHands),
				 p.filename().string()) != std::end(kNegativesWithHands);
	});

	// Built aside, so that a failure leaves out empty rather than half filled.
	std::vector<PatchSample> built;
	Builder b(built);
	// The tracker's cascade (FaceConfig's default), and the eye cascade installed beside it.
	const fs::path face_cascade = FaceConfig{}.cascade_path;
	const fs::path eye_cascade = face_cascade.parent_path() / kEyeCascade;
	const std::pair<cv::CascadeClassifier *, fs::path> cascades[] = {{&b.faces, face_cascade},
									 {&b.eyes, eye_cascade}};
	for (const auto &[cascade, path] : cascades)
		if (!cascade->load(path.string())) {
			if (error)
				*error = "patch set: cannot load cascade '" + path.string() +
					 "' (Debian package opencv-data)";
			return false;
		}

	const fs::path face_video = data_dir / "videos" / kFaceVideo;
	const bool have_video = fs::exists(face_video);
	const size_t total = asl_images.size() + digit_images.size() + negative_images.size() +
			     (have_video ? 1 : 0);
	size_t done = 0;
	const auto step = [&] {
		++done;
		if (progress)
			progress(double(done) / double(total));
	};
	for (const fs::path &path : asl_images) {
		// images/X.jpg -> labels/X.txt
		const fs::path label =
			path.parent_path().parent_path() / "labels" / path.stem().concat(".txt");
		const std::string key = "asl_letters/" +
					path.parent_path().parent_path().filename().string() + "/" +
					path.filename().string();
		if (!b.asl_image(path, label, key, error))
			return false;
		step();
	}
	for (const fs::path &path : digit_images) {
		const std::string source = "sign_digits/" + path.parent_path().filename().string() +
					   "/" + path.filename().string();
		if (!b.digit_image(path, source, error))
			return false;
		step();
	}
	for (const fs::path &path : negative_images) {
		if (!b.negative_image(path, "negatives/" + path.filename().string(), error))
			return false;
		step();
	}

	if (have_video) {
		if (!b.video_faces(face_video, error))
			return false;
		step();
	}

	std::sort(built.begin(), built.end(), [](const PatchSample &a, const PatchSample &b) {
		if (a.image != b.image)
			return a.image.native() < b.image.native();
		if (a.frame != b.frame)
			return a.frame < b.frame;
		return std::tuple(a.box.x, a.box.y, a.box.width, a.box.height, int(a.kind)) <
		       std::tuple(b.box.x, b.box.y, b.box.width, b.box.height, int(b.kind));
	});
	out.samples = std::move(built);
	return true;
}

} // namespace handtrack
