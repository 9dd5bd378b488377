#include "handtrack/synthetic_scene.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <stdexcept>

namespace handtrack
{

namespace
{

constexpr double kPi = 3.14159265358979323846;
constexpr double kDesignWidth = 640.0;
constexpr double kDesignHeight = 480.0;

// One tone for face, neck, hands and the distractor, so a histogram learnt on the face
// matches the hands: HSV about (11, 102, 200) in OpenCV units.
const cv::Vec3d kSkin{120.0, 150.0, 200.0};
// Cloth and hair are dark so that only hands, neck and face fall in the skin range.
const cv::Vec3d kShirt{74.0, 44.0, 37.0};
const cv::Vec3d kSleeve{80.0, 49.0, 42.0};
const cv::Vec3d kHair{30.0, 31.0, 39.0};

// The layout, in units of a 640x480 frame.
const cv::Point2d kFaceCentre{320.0, 108.0};
constexpr double kFaceHalfWidth = 50.0;
constexpr double kFaceHalfHeight = 62.0;
const cv::Point2d kRightShoulder{190.0, 246.0}, kLeftShoulder{450.0, 246.0};
const cv::Point2d kRightElbow{176.0, 440.0}, kLeftElbow{464.0, 440.0};
constexpr double kUpperArmRadius = 23.0;
constexpr double kForearmRadius = 17.0;
constexpr double kWristRadius = 14.5;
constexpr double kPalmHalfWidth = 20.0;
constexpr double kPalmHalfHeight = 25.0;
// Farthest any hand pixel gets from the palm centre (fingertip), with room for rounding.
constexpr double kHandReach = 48.0;
constexpr double kMaxHandScale = 1.6;

// Sub-pixel drawing: OpenCV's fixed-point coordinates with 4 fractional bits.
constexpr int kShift = 4;
constexpr double kFixedOne = 16.0;

cv::Point fixed_point(cv::Point2d p)
{
	return {cvRound(p.x * kFixedOne), cvRound(p.y * kFixedOne)};
}
int fixed_length(double v)
{
	return std::max(1, cvRound(v * kFixedOne));
}

double smoothstep(double t)
{
	t = std::clamp(t, 0.0, 1.0);
	return t * t * (3.0 - 2.0 * t);
}

std::uint32_t mix_bits(std::uint32_t h)
{
	h ^= h >> 16;
	h *= 0x7feb352dU;
	h ^= h >> 15;
	h *= 0x846ca68bU;
	h ^= h >> 16;
	return h;
}

// A per-pixel value that depends only on its arguments, so noise never depends on the
// order in which frames are rendered.
std::uint32_t hash_xyz(int x, int y, int z)
{
	std::uint32_t h = mix_bits(static_cast<std::uint32_t>(z) + 0x9e3779b9U);
	h = mix_bits(h ^ static_cast<std::uint32_t>(y));
	return mix_bits(h ^ static_cast<std::uint32_t>(x) * 0x85ebca6bU);
}

// Uniform in [-amplitude, amplitude], one independent value per byte of the hash.
double hash_noise(std::uint32_t h, int byte, double amplitude)
{
	const double unit = static_cast<double>((h >> (8 * byte)) & 0xffU) / 255.0;
	return (2.0 * unit - 1.0) * amplitude;
}

// Unit-variance blobs about `cell` pixels across (taller by `stretch`): low-frequency
// variation, not grain.
cv::Mat smooth_noise(cv::Size size, double cell, cv::RNG &rng, double stretch = 1.0)
{
	const cv::Size grid(std::max(2, cvCeil(size.width / cell) + 1),
			    std::max(2, cvCeil(size.height / (cell * stretch)) + 1));
	cv::Mat coarse(grid, CV_32F);
	rng.fill(coarse, cv::RNG::NORMAL, 0.0, 1.0);
	cv::Mat fine;
	cv::resize(coarse, fine, size, 0.0, 0.0, cv::INTER_CUBIC);
	return fine;
}

cv::Vec3b to_pixel(const cv::Vec3d &bgr)
{
	return {cv::saturate_cast<uchar>(bgr[0]), cv::saturate_cast<uchar>(bgr[1]),
		cv::saturate_cast<uchar>(bgr[2])};
}

cv::Scalar to_scalar(const cv::Vec3d &bgr)
{
	return {bgr[0], bgr[1], bgr[2]};
}

// A segment with round ends whose radius may change along it (a limb or a finger), drawn
// as a convex quadrilateral plus two discs.
void draw_capsule(cv::Mat &img, cv::Point2d a, cv::Point2d b, double radius_a, double radius_b,
		  const cv::Scalar &colour)
{
	const cv::Point2d along = b - a;
	const double length = std::hypot(along.x, along.y);
	if (length > 1e-6) {
		const cv::Point2d normal(-along.y / length, along.x / length);
		const std::array<cv::Point, 4> corners{
			fixed_point(a + normal * radius_a), fixed_point(b + normal * radius_b),
			fixed_point(b - normal * radius_b), fixed_point(a - normal * radius_a)};
		cv::fillConvexPoly(img, corners.data(), 4, colour, cv::LINE_8, kShift);
	}
	cv::circle(img, fixed_point(a), fixed_length(radius_a), colour, cv::FILLED, cv::LINE_8,
		   kShift);
	cv::circle(img, fixed_point(b), fixed_length(radius_b), colour, cv::FILLED, cv::LINE_8,
		   kShift);
}

void draw_ellipse(cv::Mat &img, cv::Point2d centre, cv::Size2d half_axes, double angle_deg,
		  const cv::Scalar &colour, int thickness = cv::FILLED, int line_type = cv::LINE_8,
		  double start_deg = 0.0, double end_deg = 360.0)
{
	cv::ellipse(img, fixed_point(centre),
		    cv::Size(fixed_length(half_axes.width), fixed_length(half_axes.height)),
		    angle_deg, start_deg, end_deg, colour, thickness, line_type, kShift);
}

// Fills masked pixels with cloth: the colour, large soft folds and fine weave noise.
void paint_cloth(cv::Mat &bgr, const cv::Mat &mask, const cv::Vec3d &colour, const cv::Mat &folds,
		 int seed)
{
	for (int y = 0; y < bgr.rows; ++y) {
		const uchar *m = mask.ptr<uchar>(y);
		const float *f = folds.ptr<float>(y);
		cv::Vec3b *out = bgr.ptr<cv::Vec3b>(y);
		for (int x = 0; x < bgr.cols; ++x) {
			if (!m[x])
				continue;
			const std::uint32_t h = hash_xyz(x, y, seed);
			const double light =
				1.0 + 0.03 * std::clamp(static_cast<double>(f[x]), -2.0, 2.0);
			const double weave = hash_noise(h, 0, 4.0);
			out[x] = to_pixel(colour * light + cv::Vec3d(weave, weave, weave));
		}
	}
}

// Fills masked pixels with skin: tone plus texture, times a shading factor.
void paint_skin(cv::Mat &bgr, const cv::Mat &mask, const cv::Mat &shade, const cv::Mat &texture)
{
	for (int y = 0; y < bgr.rows; ++y) {
		const uchar *m = mask.ptr<uchar>(y);
		const float *s = shade.ptr<float>(y);
		const cv::Vec3f *t = texture.ptr<cv::Vec3f>(y);
		cv::Vec3b *out = bgr.ptr<cv::Vec3b>(y);
		for (int x = 0; x < bgr.cols; ++x) {
			if (m[x])
				out[x] = to_pixel((kSkin + cv::Vec3d(t[x])) *
						  static_cast<double>(s[x]));
		}
	}
}

// Skin texture: blotches of a few percent in brightness plus per-channel grain, as offsets
// to the skin tone.
cv::Mat make_skin_texture(cv::Size size, double pixels_per_unit, cv::RNG &rng)
{
	const cv::Mat blotches = smooth_noise(size, 9.0 * pixels_per_unit, rng);
	const cv::Mat tint = smooth_noise(size, 16.0 * pixels_per_unit, rng);
	cv::Mat texture(size, CV_32FC3);
	for (int y = 0; y < size.height; ++y) {
		const float *b = blotches.ptr<float>(y);
		const float *t = tint.ptr<float>(y);
		cv::Vec3f *out = texture.ptr<cv::Vec3f>(y);
		for (int x = 0; x < size.width; ++x) {
			const std::uint32_t h = hash_xyz(x, y, 0x5c1);
			const double light =
				0.045 * std::clamp(static_cast<double>(b[x]), -2.0, 2.0);
			const double redness =
				3.0 * std::clamp(static_cast<double>(t[x]), -2.0, 2.0);
			for (int c = 0; c < 3; ++c) {
				const double grain = hash_noise(h, c, 4.0);
				out[x][c] = static_cast<float>(kSkin[c] * light + grain +
							       (c == 2 ? redness : 0.0));
			}
		}
	}
	return texture;
}

// ---- the hands ----

struct HandRaster {
	cv::Mat mask;         // CV_8U canvas, 255 on the hand
	cv::Mat shade;        // CV_32F canvas, multiplies the skin tone
	cv::Point origin;     // the canvas' top-left pixel in the frame
	cv::Point2d centroid; // of the whole mask, frame pixels
	cv::Point2d wrist;    // frame pixels
	double wrist_radius = 0.0;
};

// Palm ellipse, four fingers and a two-segment thumb. mirror = +1 puts the thumb on the
// image's right, which is how a signer's right hand looks with the palm to the camera.
HandRaster draw_hand(cv::Point2d palm_px, double tilt, double px, int mirror)
{
	HandRaster hand;
	const int reach = cvCeil(kHandReach * px) + 2;
	hand.origin = cv::Point(cvFloor(palm_px.x) - reach, cvFloor(palm_px.y) - reach);
	const cv::Size canvas(2 * reach + 1, 2 * reach + 1);
	hand.mask = cv::Mat::zeros(canvas, CV_8U);
	const cv::Point2d palm = palm_px - cv::Point2d(hand.origin);
	const cv::Point2d up(std::sin(tilt), -std::cos(tilt));
	const cv::Point2d across(std::cos(tilt), std::sin(tilt));
	const double side = mirror;
	const cv::Scalar on(255);

	draw_ellipse(hand.mask, palm, {kPalmHalfWidth * px, kPalmHalfHeight * px},
		     tilt * 180.0 / kPi, on);
	// Index to little finger; they fan out a little and touch at the base.
	constexpr std::array<double, 4> kFingerLength{25.0, 28.0, 26.0, 20.0};
	constexpr double kFingerRadius = 4.7;
	std::array<cv::Point2d, 4> base{}, direction{};
	for (int j = 0; j < 4; ++j) {
		const double lateral = side * (13.2 - 8.8 * j);
		const double fan = side * 0.05 * (1.5 - j);
		direction[j] = up * std::cos(fan) + across * std::sin(fan);
		base[j] = palm + (up * 12.0 + across * lateral) * px;
		draw_capsule(hand.mask, base[j], base[j] + direction[j] * (kFingerLength[j] * px),
			     kFingerRadius * px, kFingerRadius * px * 0.92, on);
	}
	const cv::Point2d thumb_base = palm + (across * (side * 11.0) - up * 8.0) * px;
	const cv::Point2d thumb_knuckle = palm + (across * (side * 24.0) + up * 3.0) * px;
	const cv::Point2d thumb_tip = palm + (across * (side * 30.0) + up * 15.0) * px;
	draw_capsule(hand.mask, thumb_base, thumb_knuckle, 6.5 * px, 5.6 * px, on);
	draw_capsule(hand.mask, thumb_knuckle, thumb_tip, 5.6 * px, 5.0 * px, on);

	// Creases between the fingers and across the palm, then darker edges for some relief.
	hand.shade = cv::Mat(canvas, CV_32F, cv::Scalar(1.0));
	for (int j = 0; j < 3; ++j) {
		const cv::Point2d start = (base[j] + base[j + 1]) * 0.5 + up * (6.0 * px);
		const cv::Point2d dir = (direction[j] + direction[j + 1]) * 0.5;
		const double length = 0.8 * std::min(kFingerLength[j], kFingerLength[j + 1]);
		cv::line(hand.shade, fixed_point(start), fixed_point(start + dir * (length * px)),
			 cv::Scalar(0.84), std::max(1, cvRound(0.9 * px)), cv::LINE_8, kShift);
	}
	draw_ellipse(hand.shade, palm + up * (6.0 * px), {14.0 * px, 9.0 * px}, tilt * 180.0 / kPi,
		     cv::Scalar(0.88), std::max(1, cvRound(1.1 * px)), cv::LINE_8, 200.0, 320.0);
	cv::Mat distance;
	cv::distanceTransform(hand.mask, distance, cv::DIST_L2, 3);
	const double rim = 3.0 * px;
	for (int y = 0; y < canvas.height; ++y) {
		const float *d = distance.ptr<float>(y);
		float *s = hand.shade.ptr<float>(y);
		for (int x = 0; x < canvas.width; ++x)
			s[x] *= static_cast<float>(0.84 + 0.16 * std::min(1.0, d[x] / rim));
	}

	const cv::Moments moments = cv::moments(hand.mask, true);
	hand.centroid = cv::Point2d(hand.origin) +
			cv::Point2d(moments.m10 / moments.m00, moments.m01 / moments.m00);
	hand.wrist = palm_px - up * ((kPalmHalfHeight - 6.0) * px);
	hand.wrist_radius = kWristRadius * px;
	return hand;
}

// A frame-sized mask of zeros in m, its memory kept when it has the size.
void clear_mask(cv::Mat &m, cv::Size size)
{
	m.create(size, CV_8U);
	m.setTo(0);
}

// Copies a hand's canvas into a frame-sized mask (clipped at the frame's edge).
void frame_mask(const HandRaster &hand, cv::Size size, cv::Mat &full)
{
	clear_mask(full, size);
	const cv::Rect canvas(hand.origin, hand.mask.size());
	const cv::Rect inside = canvas & cv::Rect(cv::Point(), size);
	if (!inside.empty())
		hand.mask(inside - hand.origin).copyTo(full(inside));
}

void paint_hand(cv::Mat &bgr, const HandRaster &hand, const cv::Mat &texture, bool mirror_texture)
{
	const cv::Rect canvas(hand.origin, hand.mask.size());
	const cv::Rect inside = canvas & cv::Rect(0, 0, bgr.cols, bgr.rows);
	for (int y = inside.y; y < inside.y + inside.height; ++y) {
		const int cy = y - hand.origin.y;
		const uchar *m = hand.mask.ptr<uchar>(cy);
		const float *s = hand.shade.ptr<float>(cy);
		// The texture is pinned to the hand, so it moves with it; the other hand reads it
		// mirrored so the two do not look stamped from one mould.
		const cv::Vec3f *t = texture.ptr<cv::Vec3f>(cy);
		cv::Vec3b *out = bgr.ptr<cv::Vec3b>(y);
		for (int x = inside.x; x < inside.x + inside.width; ++x) {
			const int cx = x - hand.origin.x;
			if (!m[cx])
				continue;
			const cv::Vec3f &tex = t[mirror_texture ? hand.mask.cols - 1 - cx : cx];
			out[x] = to_pixel((kSkin + cv::Vec3d(tex)) * static_cast<double>(s[cx]));
		}
	}
}

// A forearm in its sleeve, from the elbow to the wrist, with a darker cuff; its mask into
// mask (cloth and cuff are scratch).
void draw_sleeve(cv::Mat &bgr, cv::Point2d elbow, const HandRaster &hand, double px, int seed,
		 cv::Mat &mask, cv::Mat &cloth, cv::Mat &cuff)
{
	clear_mask(mask, bgr.size());
	const double elbow_radius = kForearmRadius * px;
	// A thin dark seam around the sleeve keeps the forearm visible against the shirt.
	const double seam = 1.4 * px;
	draw_capsule(mask, elbow, hand.wrist, elbow_radius + seam, hand.wrist_radius + seam,
		     cv::Scalar(255));
	clear_mask(cloth, bgr.size());
	draw_capsule(cloth, elbow, hand.wrist, elbow_radius, hand.wrist_radius, cv::Scalar(255));
	clear_mask(cuff, bgr.size());
	const cv::Point2d along = hand.wrist - elbow;
	const double length = std::max(1e-6, std::hypot(along.x, along.y));
	const cv::Point2d cuff_start = hand.wrist - along * (std::min(length, 9.0 * px) / length);
	draw_capsule(cuff, cuff_start, hand.wrist, hand.wrist_radius, hand.wrist_radius,
		     cv::Scalar(255));
	// Only the sleeve's box can be in its mask: both end circles, a pixel wider each side.
	const double reach = std::max(elbow_radius, hand.wrist_radius) + seam + 2.0;
	const cv::Rect box =
		cv::Rect(cv::Point(cvFloor(std::min(elbow.x, hand.wrist.x) - reach),
				   cvFloor(std::min(elbow.y, hand.wrist.y) - reach)),
			 cv::Point(cvCeil(std::max(elbow.x, hand.wrist.x) + reach) + 1,
				   cvCeil(std::max(elbow.y, hand.wrist.y) + reach) + 1)) &
		cv::Rect(cv::Point(), bgr.size());
	for (int y = box.y; y < box.y + box.height; ++y) {
		const uchar *m = mask.ptr<uchar>(y);
		const uchar *inner = cloth.ptr<uchar>(y);
		const uchar *c = cuff.ptr<uchar>(y);
		cv::Vec3b *out = bgr.ptr<cv::Vec3b>(y);
		for (int x = box.x; x < box.x + box.width; ++x) {
			if (!m[x])
				continue;
			const double weave = hash_noise(hash_xyz(x, y, seed), 0, 4.0);
			const double light = !inner[x] ? 0.55 : c[x] ? 0.78 : 1.08;
			out[x] = to_pixel(kSleeve * light + cv::Vec3d(weave, weave, weave));
		}
	}
}

// The hand tilts with its forearm, but less, as a relaxed wrist does.
double forearm_tilt(cv::Point2d palm, cv::Point2d elbow)
{
	const cv::Point2d along = palm - elbow;
	const double from_vertical = std::atan2(along.x, -along.y);
	return std::clamp(0.45 * from_vertical, -0.5, 0.5);
}

// ---- the "wristband" scene ----

// A band round the right wrist, from the wrist point towards the elbow and as wide as the
// wrist; the palm covers its first few units, so about 9-10 show beyond it.
constexpr double kBandLength = 15.0;
constexpr int kBandRows = 3;    // from the palm towards the elbow
constexpr int kBandColumns = 6; // across the wrist
// Black, white, grey, a saturated blue and a saturated green: none near the skin tone in
// hue or saturation, and far apart in brightness, so the band has corners and blobs.
const cv::Vec3b kBandBlack{24, 24, 24}, kBandWhite{236, 236, 236}, kBandGrey{128, 128, 128};
const cv::Vec3b kBandBlue{210, 90, 20}, kBandGreen{60, 190, 50};
// A checker with a few coloured marks, laid out so that no two parts look alike.
const std::array<std::array<cv::Vec3b, kBandColumns>, kBandRows> kBandPattern{{
	{kBandBlack, kBandWhite, kBandBlack, kBandWhite, kBandBlack, kBandWhite},
	{kBandWhite, kBandBlack, kBandBlue, kBandBlack, kBandWhite, kBandGreen},
	{kBandBlack, kBandWhite, kBandBlack, kBandWhite, kBandGrey, kBandWhite},
}};

// Paints the band over the sleeve, pinned to the forearm so it moves and turns with the hand,
// and draws its frame-sized mask into mask. Drawn without anti-aliasing, so that no pixel
// blends a band colour into skin or cloth.
void paint_band(cv::Mat &bgr, cv::Point2d elbow, const HandRaster &hand, double px, cv::Mat &mask)
{
	clear_mask(mask, bgr.size());
	cv::Point2d along = elbow - hand.wrist;
	const double forearm = std::hypot(along.x, along.y);
	if (forearm < 1e-6)
		return;
	along /= forearm;
	const cv::Point2d across(-along.y, along.x);
	// Never past the elbow, when the hand comes down beside it.
	const double length = std::min(kBandLength, forearm / px);
	const double half_width = kWristRadius;
	const cv::Point2d end = hand.wrist + along * (length * px);
	const std::array<cv::Point2d, 4> corners{
		hand.wrist + across * (half_width * px), hand.wrist - across * (half_width * px),
		end + across * (half_width * px), end - across * (half_width * px)};
	cv::Point2d low = corners[0], high = corners[0];
	for (const cv::Point2d &c : corners) {
		low = {std::min(low.x, c.x), std::min(low.y, c.y)};
		high = {std::max(high.x, c.x), std::max(high.y, c.y)};
	}
	const cv::Rect box = cv::Rect(cv::Point(cvFloor(low.x), cvFloor(low.y)),
				      cv::Point(cvCeil(high.x) + 1, cvCeil(high.y) + 1)) &
			     cv::Rect(cv::Point(), bgr.size());
	const double row_length = kBandLength / kBandRows;
	const double column_width = 2.0 * half_width / kBandColumns;
	for (int y = box.y; y < box.y + box.height; ++y) {
		uchar *m = mask.ptr<uchar>(y);
		cv::Vec3b *out = bgr.ptr<cv::Vec3b>(y);
		for (int x = box.x; x < box.x + box.width; ++x) {
			const cv::Point2d d = cv::Point2d(x, y) - hand.wrist;
			const double u = d.dot(along) / px;
			const double v = d.dot(across) / px;
			if (u < 0.0 || u >= length || std::abs(v) > half_width)
				continue;
			const int row = std::min(kBandRows - 1, static_cast<int>(u / row_length));
			const int column =
				std::clamp(static_cast<int>((v + half_width) / column_width), 0,
					   kBandColumns - 1);
			out[x] = kBandPattern[row][column];
			m[x] = 255;
		}
	}
}

// ---- the "rwth" recording ----

constexpr const char *kRwthRelative = "trajectories/rwth_boston104/hands_condensed.csv";
// Video 174 (signer man-1, 117 frames): both hands move over the whole chest, and the
// right hand crosses over the left and back (frames 43-57), then again near the end.
constexpr const char *kRwthVideo = "174";

std::optional<std::filesystem::path> find_rwth_file()
{
	std::vector<std::filesystem::path> candidates;
	if (const char *data = std::getenv("HANDTRACK_DATA"); data != nullptr && *data != '\0')
		candidates.emplace_back(std::filesystem::path(data) / kRwthRelative);
	candidates.emplace_back(std::filesystem::path("../shared/data") / kRwthRelative);
#ifdef HANDTRACK_SOURCE_DIR
	candidates.emplace_back(std::filesystem::path(HANDTRACK_SOURCE_DIR) / "../shared/data" /
				kRwthRelative);
#endif
	for (const std::filesystem::path &candidate : candidates) {
		std::error_code error;
		if (std::filesystem::is_regular_file(candidate, error))
			return candidate;
	}
	return std::nullopt;
}

struct RecordedMotion {
	std::vector<cv::Point2d> right, left, nose; // original pixels
};

std::optional<RecordedMotion> read_rwth_video(const std::filesystem::path &file)
{
	std::ifstream in(file);
	std::string line;
	if (!in || !std::getline(in, line))
		return std::nullopt;
	const std::array<std::string, 8> wanted{"video",  "frame",  "right-x", "right-y",
						"left-x", "left-y", "nose-x",  "nose-y"};
	std::array<int, 8> column{};
	column.fill(-1);
	{
		std::stringstream header(line);
		std::string name;
		for (int i = 0; std::getline(header, name, ','); ++i) {
			while (!name.empty() && (name.back() == '\r' || name.back() == ' '))
				name.pop_back();
			for (std::size_t w = 0; w < wanted.size(); ++w)
				if (name == wanted[w])
					column[w] = i;
		}
	}
	if (std::find(column.begin(), column.end(), -1) != column.end())
		return std::nullopt;
	std::vector<std::pair<int, std::array<double, 6>>> rows;
	while (std::getline(in, line)) {
		std::vector<std::string> fields;
		std::stringstream row(line);
		std::string field;
		while (std::getline(row, field, ','))
			fields.push_back(field);
		if (static_cast<int>(fields.size()) <=
		    *std::max_element(column.begin(), column.end()))
			continue;
		if (fields[column[0]] != kRwthVideo)
			continue;
		try {
			std::array<double, 6> values{};
			for (int k = 0; k < 6; ++k)
				values[k] = std::stod(fields[column[k + 2]]);
			rows.emplace_back(std::stoi(fields[column[1]]), values);
		} catch (const std::exception &) {
			return std::nullopt;
		}
	}
	if (rows.size() < 60)
		return std::nullopt;
	std::sort(rows.begin(), rows.end(),
		  [](const auto &a, const auto &b) { return a.first < b.first; });
	RecordedMotion motion;
	for (const auto &[frame, v] : rows) {
		motion.right.emplace_back(v[0], v[1]);
		motion.left.emplace_back(v[2], v[3]);
		motion.nose.emplace_back(v[4], v[5]);
	}
	return motion;
}

// The annotations are whole pixels of a small video and jitter by a pixel or two;
// a short Gaussian over time makes the motion as smooth as the hand was.
std::vector<cv::Point2d> smooth_over_time(const std::vector<cv::Point2d> &track, double sigma)
{
	const int radius = cvCeil(3.0 * sigma);
	const int n = static_cast<int>(track.size());
	std::vector<cv::Point2d> out(track.size());
	for (int i = 0; i < n; ++i) {
		cv::Point2d sum;
		double weight = 0.0;
		for (int d = -radius; d <= radius; ++d) {
			const int j = std::clamp(i + d, 0, n - 1);
			const double w = std::exp(-0.5 * d * d / (sigma * sigma));
			sum += track[j] * w;
			weight += w;
		}
		out[i] = sum / weight;
	}
	return out;
}

// Maps the recording into the design frame: offsets from the nose, scaled so that the
// highest hand stays below the chin (the face must stay detectable) and the resting hands
// sit low on the chest, and centred on the signing space.
void map_recording(const RecordedMotion &raw, std::vector<cv::Point2d> &right,
		   std::vector<cv::Point2d> &left)
{
	const std::vector<cv::Point2d> r = smooth_over_time(raw.right, 1.5);
	const std::vector<cv::Point2d> l = smooth_over_time(raw.left, 1.5);
	const std::vector<cv::Point2d> nose = smooth_over_time(raw.nose, 3.0);
	double top = 1e9, bottom = -1e9, mid_x = 0.0;
	for (std::size_t i = 0; i < r.size(); ++i) {
		top = std::min({top, r[i].y - nose[i].y, l[i].y - nose[i].y});
		bottom = std::max({bottom, r[i].y - nose[i].y, l[i].y - nose[i].y});
		mid_x += 0.5 * (r[i].x + l[i].x) - nose[i].x;
	}
	mid_x /= static_cast<double>(r.size());
	constexpr double kHighest = 232.0, kLowest = 420.0;
	const double scale = (kLowest - kHighest) / std::max(1.0, bottom - top);
	auto place = [&](cv::Point2d hand, cv::Point2d at_nose) {
		const cv::Point2d offset = hand - at_nose;
		return cv::Point2d(
			std::clamp(kFaceCentre.x + (offset.x - mid_x) * scale, 60.0, 580.0),
			kHighest + (offset.y - top) * scale);
	};
	right.clear();
	left.clear();
	for (std::size_t i = 0; i < r.size(); ++i) {
		right.push_back(place(r[i], nose[i]));
		left.push_back(place(l[i], nose[i]));
	}
}

// Used when the recording is absent: a sentence-like motion with one crossing and back.
void fallback_motion(std::vector<cv::Point2d> &right, std::vector<cv::Point2d> &left)
{
	constexpr int kFrames = 120;
	right.clear();
	left.clear();
	for (int t = 0; t < kFrames; ++t) {
		const double phase = 2.0 * kPi * t / kFrames;
		const double lift = smoothstep(t / 15.0) * smoothstep((kFrames - 1 - t) / 15.0);
		right.emplace_back(320.0 - 90.0 * std::cos(phase) + 15.0 * std::sin(3.0 * phase),
				   410.0 - lift * (110.0 + 25.0 * std::sin(2.0 * phase)));
		left.emplace_back(320.0 + 85.0 * std::cos(phase) - 12.0 * std::sin(2.0 * phase),
				  415.0 - lift * (80.0 - 20.0 * std::cos(3.0 * phase)));
	}
}

std::string rwth_description()
{
	const std::optional<std::filesystem::path> file = find_rwth_file();
	if (file && read_rwth_video(*file))
		return std::string("real human hand motion: RWTH-BOSTON-104 video ") + kRwthVideo +
		       " from " + file->string() + " (hands cross; right hand in front)";
	return "FALLBACK built-in smooth trajectory with a crossing: " +
	       std::string(kRwthRelative) +
	       " not found under $HANDTRACK_DATA, ./../shared/data or the source tree";
}

// ---- scene table ----

struct SceneEntry {
	const char *name;
	int frames;
};

constexpr std::array<SceneEntry, 9> kSceneTable{{
	{"basic", 120},
	{"crossing", 120},
	{"occlusion", 120},
	{"still", 120},
	{"distractor", 120},
	{"illumination", 150},
	{"face_turn", 120},
	{"rwth", 0}, // the recording's length
	{"wristband", 200},
}};

// "face_turn": frames with the head turned (profile, then back of the head, then profile).
constexpr int kTurnStart = 50;
constexpr int kTurnEnd = 70;
constexpr int kTurnProfileFrames = 4;

// The same gentle loops serve every scene that is not about the hands' paths.
cv::Point2d basic_right(int t)
{
	const double w = 2.0 * kPi * t / 80.0;
	return {215.0 + 30.0 * std::cos(w), 322.0 + 22.0 * std::sin(w)};
}

double basic_left_phase(int t)
{
	return 2.0 * kPi * t / 64.0 + 0.7;
}

cv::Point2d basic_left(int t)
{
	const double w = basic_left_phase(t);
	return {425.0 - 28.0 * std::cos(w), 318.0 + 24.0 * std::sin(w)};
}

// "wristband": a static skin-coloured ball in front of the torso, from kBallFirstFrame on.
const cv::Point2d kBallCentre{150.0, 400.0};
constexpr double kBallRadius = 22.0;
constexpr int kBallFirstFrame = 20;
// The right hand's path: the basic loop; a dart to rest beside the ball's upper right;
// straight down out of the frame; across below it; up on the far side of the ball, right
// of the face; and a gentle loop there.
constexpr int kDartStart = 60, kDartFrames = 7, kDropStart = 80, kDropEnd = 104;
constexpr int kRiseStart = 115, kLoopStart = 140;
// At rest and all the way down past the ball, the hand's skin stays 6-7 units from the
// ball's (3 pixels at 320x240): they look touching but are never one skin blob.
const cv::Point2d kBesideBall{199.0, 390.0};
// Out of sight, fingertips included (from frame 96 to 118).
constexpr double kBelowFrame = 575.0;
// Low on the chest: the left hand's loop fills the chest's right half higher up, and the
// hands' skin stays about 20 units apart here.
const cv::Point2d kFarSide{340.0, 378.0};
constexpr double kFarLoop = 12.0; // the loop's radius, design units

// 0 to 1 at a steady speed but for short ramps at either end: a quick start and an
// abrupt stop.
double dart(double s)
{
	s = std::clamp(s, 0.0, 1.0);
	constexpr double ramp = 0.2, speed = 1.0 / (1.0 - ramp);
	if (s < ramp)
		return 0.5 * speed * s * s / ramp;
	if (s > 1.0 - ramp)
		return 1.0 - 0.5 * speed * (1.0 - s) * (1.0 - s) / ramp;
	return speed * (s - 0.5 * ramp);
}

cv::Point2d wristband_right(int t)
{
	if (t < kDartStart)
		return basic_right(t);
	if (t < kDropStart) {
		const cv::Point2d from = basic_right(kDartStart);
		return from + (kBesideBall - from) * dart((t - kDartStart) / double(kDartFrames));
	}
	if (t < kDropEnd) {
		const double s = smoothstep((t - kDropStart) / double(kDropEnd - kDropStart));
		return {kBesideBall.x, kBesideBall.y + (kBelowFrame - kBesideBall.y) * s};
	}
	if (t < kRiseStart) {
		const double s = smoothstep((t - kDropEnd) / double(kRiseStart - kDropEnd));
		return {kBesideBall.x + (kFarSide.x - kBesideBall.x) * s, kBelowFrame};
	}
	if (t < kLoopStart) {
		// Fast out of the bottom edge, slowing into the loop's centre.
		const double s = (t - kRiseStart) / double(kLoopStart - kRiseStart);
		const double rise = 1.0 - (1.0 - s) * (1.0 - s);
		return {kFarSide.x, kBelowFrame + (kFarSide.y - kBelowFrame) * rise};
	}
	// In step with the left hand's loop, so the two keep their distance.
	const double w = basic_left_phase(t);
	const double grow = smoothstep((t - kLoopStart) / 15.0);
	return kFarSide + cv::Point2d(-std::cos(w), std::sin(w)) * (grow * kFarLoop);
}

} // namespace

struct SyntheticScene::HandPose {
	cv::Point2d palm;   // design units
	double tilt = 0.0;  // radians; positive turns the fingers towards the image's right
	double scale = 1.0; // above 1 when the hand comes towards the camera
};

struct SyntheticScene::FramePlan {
	std::array<HandPose, 2> hands; // [0] right, [1] left
	int front = 0;                 // the hand drawn last, over the other
	double gain = 1.0;
	HeadView view = HeadView::Frontal;
	std::optional<cv::Point2d> ball; // the distractor's centre, design units
	double ball_radius = 24.0;       // design units
	bool ball_in_front = false;      // in front of everything, not behind the person
	bool wristband = false;          // on the right hand
};

const std::vector<SceneInfo> &SyntheticScene::scenes()
{
	static const std::vector<SceneInfo> list{
		{"basic",
		 "both hands loop gently at chest height, well apart; the reference scene"},
		{"crossing",
		 "the hands cross in front of the chest, swap image sides and cross back "
		 "(two crossings, partial overlap while passing)"},
		{"occlusion",
		 "the right hand comes towards the camera and passes in front of the left, "
		 "hiding it completely for several frames"},
		{"still",
		 "the right hand is held perfectly still for the first 60 frames (2 s) while "
		 "the left moves; then it moves too"},
		{"distractor", "a skin-coloured ball moves through the background beside the head, "
			       "away from the hands"},
		{"illumination", "global brightness drifts slowly by +-20% while the hands loop"},
		{"face_turn",
		 "the head turns away (profile, back of the head) for 20 frames in the "
		 "middle; face_frontal is false there"},
		{"rwth", rwth_description()},
		{"wristband",
		 "the right hand wears a textured wristband (black, white, blue, green; no "
		 "skin colour); a skin-coloured ball sits in front of the torso from frame 20; "
		 "the right hand darts to the ball and stops beside it (never touching), leaves "
		 "the frame at the bottom, and returns on the far side of the ball, right of the "
		 "face"},
	};
	return list;
}

bool SyntheticScene::exists(std::string_view name, std::string *error)
{
	for (const SceneEntry &entry : kSceneTable)
		if (name == entry.name)
			return true;
	if (error != nullptr) {
		std::string valid;
		for (const SceneEntry &entry : kSceneTable)
			valid += (valid.empty() ? "" : ", ") + std::string(entry.name);
		*error = "unknown synthetic scene '" + std::string(name) +
			 "'; valid scenes: " + valid;
	}
	return false;
}

SyntheticScene::SyntheticScene(std::string_view name, cv::Size size) : name_(name), size_(size)
{
	std::string error;
	if (!exists(name, &error))
		throw std::invalid_argument(error);
	if (size.width < 64 || size.height < 48)
		throw std::invalid_argument("synthetic scene size must be at least 64x48");
	for (std::size_t i = 0; i < kSceneTable.size(); ++i) {
		if (name == kSceneTable[i].name) {
			kind_ = static_cast<Kind>(i);
			frames_ = kSceneTable[i].frames;
		}
	}
	scale_ = std::min(size.width / kDesignWidth, size.height / kDesignHeight);
	origin_ = cv::Point2d((size.width - kDesignWidth * scale_) / 2.0,
			      (size.height - kDesignHeight * scale_) / 2.0);

	if (kind_ == Kind::Rwth) {
		std::optional<RecordedMotion> recording;
		if (const std::optional<std::filesystem::path> file = find_rwth_file())
			recording = read_rwth_video(*file);
		if (recording)
			map_recording(*recording, recorded_right_, recorded_left_);
		else
			fallback_motion(recorded_right_, recorded_left_);
		frames_ = static_cast<int>(recorded_right_.size());
	}

	cv::RNG rng(0x48414e44); // fixed: every run draws the same textures
	const int tile = 2 * (cvCeil(kHandReach * kMaxHandScale * scale_) + 2) + 1;
	skin_texture_ = make_skin_texture(cv::Size(tile, tile), scale_, rng);
	render_backgrounds();
}

void SyntheticScene::render_backgrounds()
{
	const cv::Size size = size_;
	const double px = scale_;
	cv::RNG rng(0x57414c4c);

	// Wall: blue-grey, so it never falls in the skin range, with soft blotches, faint
	// wallpaper stripes, a rail, a door frame and a picture, so it is not uniform.
	background_.create(size, CV_8UC3);
	{
		const cv::Mat blotches = smooth_noise(size, 70.0 * px, rng);
		const cv::Mat tint = smooth_noise(size, 110.0 * px, rng);
		for (int y = 0; y < size.height; ++y) {
			const float *b = blotches.ptr<float>(y);
			const float *t = tint.ptr<float>(y);
			cv::Vec3b *out = background_.ptr<cv::Vec3b>(y);
			for (int x = 0; x < size.width; ++x) {
				const double design_x = (x - origin_.x) / px;
				const double stripes = 5.0 * std::cos(2.0 * kPi * design_x / 48.0);
				const double tone =
					std::clamp(static_cast<double>(t[x]), -2.5, 2.5);
				const double blotch =
					std::clamp(static_cast<double>(b[x]), -2.5, 2.5);
				const double blue = 152.0 + 12.0 * blotch + 4.0 * tone + stripes;
				out[x] = to_pixel(
					{blue, blue - 10.0 - 3.0 * tone, blue - 27.0 - 3.0 * tone});
			}
		}
		auto rect = [&](double x0, double y0, double x1, double y1, cv::Scalar colour) {
			const cv::Point2d a = to_pixels({x0, y0}), b = to_pixels({x1, y1});
			cv::rectangle(background_,
				      cv::Rect(cv::Point(cvRound(a.x), cvRound(a.y)),
					       cv::Point(cvRound(b.x), cvRound(b.y))),
				      colour, cv::FILLED);
		};
		rect(-400.0, 196.0, 1040.0, 203.0, {128, 122, 116}); // rail behind the shoulders
		rect(18.0, -100.0, 36.0, 580.0, {102, 104, 100});    // door frame
		rect(36.0, -100.0, 40.0, 580.0, {70, 72, 70});
		rect(476.0, 38.0, 604.0, 152.0, {58, 58, 60});    // picture frame
		rect(484.0, 46.0, 596.0, 144.0, {205, 176, 128}); // its sky
		const std::array<cv::Point, 4> hill{
			fixed_point(to_pixels({484, 144})), fixed_point(to_pixels({484, 104})),
			fixed_point(to_pixels({560, 92})), fixed_point(to_pixels({596, 144}))};
		cv::fillConvexPoly(background_, hill.data(), 4, cv::Scalar(70, 128, 66),
				   cv::LINE_AA, kShift);
		// A white cloud: a yellow sun would sit too close to the skin hue.
		draw_ellipse(background_, to_pixels({522, 68}), cv::Size2d(16.0, 7.0) * px, 0.0,
			     cv::Scalar(238, 238, 234), cv::FILLED, cv::LINE_AA);
	}

	// The person. Cloth first, then neck and head; every part also goes into the mask.
	person_mask_ = cv::Mat::zeros(size, CV_8U);
	// Long vertical drapes: round blobs on the dark shirt read as faces to the cascade
	// once a detector equalises the histogram.
	const cv::Mat folds = smooth_noise(size, 16.0 * px, rng, 5.0);
	{
		const double bottom = (size.height - origin_.y) / px + 10.0;
		const std::vector<cv::Point2d> outline{{300, 198},    {262, 204}, {220, 214},
						       {190, 230},    {172, 254}, {164, bottom},
						       {476, bottom}, {468, 254}, {450, 230},
						       {420, 214},    {378, 204}, {340, 198}};
		std::vector<cv::Point> pts;
		for (const cv::Point2d &p : outline)
			pts.push_back(fixed_point(to_pixels(p)));
		cv::Mat torso = cv::Mat::zeros(size, CV_8U);
		cv::fillPoly(torso, std::vector<std::vector<cv::Point>>{pts}, cv::Scalar(255),
			     cv::LINE_8, kShift);
		paint_cloth(background_, torso, kShirt, folds, 11);
		person_mask_ |= torso;

		// Upper arms beside the torso, with a dark seam so the arm reads as separate.
		for (const auto &[shoulder, elbow] : {std::pair{kRightShoulder, kRightElbow},
						      std::pair{kLeftShoulder, kLeftElbow}}) {
			cv::Mat seam = cv::Mat::zeros(size, CV_8U),
				arm = cv::Mat::zeros(size, CV_8U);
			draw_capsule(seam, to_pixels(shoulder), to_pixels(elbow),
				     (kUpperArmRadius + 1.6) * px, (kUpperArmRadius + 1.6) * px,
				     cv::Scalar(255));
			draw_capsule(arm, to_pixels(shoulder), to_pixels(elbow),
				     kUpperArmRadius * px, kUpperArmRadius * px, cv::Scalar(255));
			paint_cloth(background_, seam, kShirt * 0.6, folds, 12);
			paint_cloth(background_, arm, kSleeve, folds, 13);
			person_mask_ |= seam;
		}
	}

	const cv::Mat face_texture = make_skin_texture(size, px, rng);
	const cv::Mat hair_grain = smooth_noise(size, 3.0 * px, rng);
	auto paint_hair = [&](cv::Mat &bgr, const cv::Mat &mask) {
		for (int y = 0; y < size.height; ++y) {
			const uchar *m = mask.ptr<uchar>(y);
			const float *g = hair_grain.ptr<float>(y);
			cv::Vec3b *out = bgr.ptr<cv::Vec3b>(y);
			for (int x = 0; x < size.width; ++x)
				if (m[x])
					out[x] = to_pixel(
						kHair *
						(1.0 + 0.18 * std::clamp(static_cast<double>(g[x]),
									 -2.0, 2.0)));
		}
	};
	auto ellipse_mask = [&](cv::Point2d centre, cv::Size2d half_axes) {
		cv::Mat mask = cv::Mat::zeros(size, CV_8U);
		draw_ellipse(mask, to_pixels(centre), half_axes * px, 0.0, cv::Scalar(255));
		return mask;
	};

	// Neck, with the chin's shadow at its top, and the round neckline of the shirt.
	cv::Mat neck = cv::Mat::zeros(size, CV_8U);
	{
		const std::array<cv::Point, 4> corners{
			fixed_point(to_pixels({299, 140})), fixed_point(to_pixels({341, 140})),
			fixed_point(to_pixels({343, 206})), fixed_point(to_pixels({297, 206}))};
		cv::fillConvexPoly(neck, corners.data(), 4, cv::Scalar(255), cv::LINE_8, kShift);
		draw_ellipse(neck, to_pixels({320, 201}), cv::Size2d(23, 12) * px, 0.0,
			     cv::Scalar(255), cv::FILLED, cv::LINE_8, 0.0, 180.0);
	}
	cv::Mat neck_shade(size, CV_32F, cv::Scalar(0.86));
	draw_ellipse(neck_shade, to_pixels({320, 164}), cv::Size2d(30, 12) * px, 0.0,
		     cv::Scalar(0.66));
	cv::GaussianBlur(neck_shade, neck_shade, cv::Size(), 5.0 * px);

	const cv::Mat back_hair = ellipse_mask({kFaceCentre.x, kFaceCentre.y - 12.0},
					       {kFaceHalfWidth + 6.0, kFaceHalfHeight + 4.0});
	const cv::Mat face = ellipse_mask(kFaceCentre, {kFaceHalfWidth, kFaceHalfHeight});
	// Head region, for blurring and for the turned heads.
	const cv::Point2d head_tl = to_pixels({kFaceCentre.x - 70.0, kFaceCentre.y - 90.0});
	const cv::Point2d head_br = to_pixels({kFaceCentre.x + 70.0, kFaceCentre.y + 112.0});
	const cv::Rect head_box = cv::Rect(cv::Point(cvFloor(head_tl.x), cvFloor(head_tl.y)),
					   cv::Point(cvCeil(head_br.x), cvCeil(head_br.y))) &
				  cv::Rect(cv::Point(), size);

	const cv::Mat body = background_.clone();
	const cv::Mat body_mask = person_mask_.clone();

	// Frontal face. Viola-Jones keys on brightness contrasts: an eye band darker than the
	// forehead and cheeks, a bright nose bridge between dark sockets, a dark mouth, and a
	// face lighter than the hair at its sides. Soft shading draws those; crisp features
	// on top make it read as a face; a slight blur removes the drawing's hard edges.
	auto render_frontal = [&](cv::Mat &bgr, cv::Mat &mask) {
		paint_hair(bgr, back_hair);
		paint_skin(bgr, neck, neck_shade, face_texture);
		cv::Mat shade(size, CV_32F, cv::Scalar(1.0));
		for (const double side : {-1.0, 1.0}) {
			draw_ellipse(shade, to_pixels({kFaceCentre.x + side * 23.0, 99.0}),
				     cv::Size2d(15.0, 9.5) * px, 0.0, cv::Scalar(0.66));
			cv::line(shade, fixed_point(to_pixels({320.0 + side * 6.5, 104.0})),
				 fixed_point(to_pixels({320.0 + side * 8.5, 123.0})),
				 cv::Scalar(0.86), std::max(1, cvRound(3.0 * px)), cv::LINE_8,
				 kShift);
		}
		draw_ellipse(shade, to_pixels({320, 129}), cv::Size2d(10.0, 3.5) * px, 0.0,
			     cv::Scalar(0.78));
		draw_ellipse(shade, to_pixels({320, 152}), cv::Size2d(11.0, 3.5) * px, 0.0,
			     cv::Scalar(0.88)); // under the lower lip
		cv::GaussianBlur(shade, shade, cv::Size(), 3.0 * px);
		// Darker towards the edge of the oval, as a rounded face is.
		for (int y = head_box.y; y < head_box.y + head_box.height; ++y) {
			float *s = shade.ptr<float>(y);
			for (int x = head_box.x; x < head_box.x + head_box.width; ++x) {
				const cv::Point2d d =
					(cv::Point2d(x, y) - to_pixels(kFaceCentre)) / px;
				const double rho =
					std::hypot(d.x / kFaceHalfWidth, d.y / kFaceHalfHeight);
				const double edge = std::max(0.0, rho - 0.55) / 0.45;
				s[x] *= static_cast<float>(1.0 - 0.2 * edge * edge);
			}
		}
		paint_skin(bgr, face, shade, face_texture);
		// Fringe over the top of the forehead.
		paint_hair(bgr, ellipse_mask({320, 44}, {47, 24}) & back_hair);

		const cv::Scalar brow(34, 38, 52), lid(32, 32, 42), sclera(206, 212, 220);
		const cv::Scalar iris(48, 58, 78), pupil(18, 18, 20), lips(98, 100, 168);
		for (const double side : {-1.0, 1.0}) {
			const cv::Point2d eye = to_pixels({kFaceCentre.x + side * 23.0, 100.0});
			draw_ellipse(bgr, to_pixels({kFaceCentre.x + side * 23.0, 94.0}),
				     cv::Size2d(13.0, 5.0) * px, side * -4.0, brow,
				     std::max(1, cvRound(3.2 * px)), cv::LINE_AA, 195.0, 345.0);
			draw_ellipse(bgr, eye, cv::Size2d(8.5, 4.2) * px, 0.0, sclera, cv::FILLED,
				     cv::LINE_AA);
			cv::circle(bgr, fixed_point(eye), fixed_length(3.9 * px), iris, cv::FILLED,
				   cv::LINE_AA, kShift);
			cv::circle(bgr, fixed_point(eye), fixed_length(1.8 * px), pupil, cv::FILLED,
				   cv::LINE_AA, kShift);
			draw_ellipse(bgr, eye, cv::Size2d(8.8, 4.4) * px, 0.0, lid,
				     std::max(1, cvRound(1.5 * px)), cv::LINE_AA, 185.0, 355.0);
			draw_ellipse(bgr, to_pixels({kFaceCentre.x + side * 5.0, 126.0}),
				     cv::Size2d(2.6, 1.6) * px, side * 20.0,
				     to_scalar(kSkin * 0.45), cv::FILLED, cv::LINE_AA);
		}
		draw_ellipse(bgr, to_pixels({320, 143}), cv::Size2d(15.0, 4.6) * px, 0.0, lips,
			     cv::FILLED, cv::LINE_AA);
		cv::line(bgr, fixed_point(to_pixels({305, 143})),
			 fixed_point(to_pixels({335, 143})), cv::Scalar(52, 50, 100),
			 std::max(1, cvRound(1.4 * px)), cv::LINE_AA, kShift);
		mask |= back_hair | neck | face;
	};

	// Profile: looking towards the image's right, hair over the back of the head, an ear,
	// the nose breaking the outline; no eyes or mouth facing the camera.
	auto render_profile = [&](cv::Mat &bgr, cv::Mat &mask) {
		paint_skin(bgr, neck, neck_shade, face_texture);
		cv::Mat skin = ellipse_mask({328, 110}, {40, 60});
		const std::array<cv::Point, 3> nose{fixed_point(to_pixels({360, 98})),
						    fixed_point(to_pixels({376, 122})),
						    fixed_point(to_pixels({358, 128}))};
		cv::fillConvexPoly(skin, nose.data(), 3, cv::Scalar(255), cv::LINE_8, kShift);
		cv::Mat shade(size, CV_32F, cv::Scalar(0.95));
		paint_skin(bgr, skin, shade, face_texture);
		const cv::Mat hair =
			ellipse_mask({306, 96}, {50, 62}) & ~ellipse_mask({348, 122}, {36, 52});
		paint_hair(bgr, hair);
		const cv::Mat ear = ellipse_mask({314, 112}, {7, 11});
		paint_skin(bgr, ear, shade, face_texture);
		draw_ellipse(bgr, to_pixels({315, 112}), cv::Size2d(3.5, 6.5) * px, 0.0,
			     to_scalar(kSkin * 0.6), std::max(1, cvRound(1.3 * px)), cv::LINE_AA,
			     250.0, 470.0);
		mask |= skin | hair | ear | neck;
	};

	// Back of the head: all hair, the ears just showing at the sides.
	auto render_back = [&](cv::Mat &bgr, cv::Mat &mask) {
		paint_skin(bgr, neck, neck_shade, face_texture);
		cv::Mat shade(size, CV_32F, cv::Scalar(0.9));
		const cv::Mat ears =
			ellipse_mask({267, 112}, {6, 11}) | ellipse_mask({373, 112}, {6, 11});
		paint_skin(bgr, ears, shade, face_texture);
		const cv::Mat hair =
			ellipse_mask({320, 104}, {kFaceHalfWidth + 3.0, kFaceHalfHeight + 8.0});
		paint_hair(bgr, hair);
		mask |= hair | ears | neck;
	};

	auto soften_head = [&](cv::Mat &bgr) {
		cv::Mat roi = bgr(head_box);
		cv::GaussianBlur(roi, roi, cv::Size(), 0.8 * px);
	};

	render_frontal(background_, person_mask_);
	soften_head(background_);
	if (kind_ == Kind::FaceTurn) {
		// The turned heads differ from the frontal one only inside head_box.
		cv::Mat mask = body_mask.clone();
		background_profile_ = body.clone();
		render_profile(background_profile_, mask);
		soften_head(background_profile_);
		background_back_ = body.clone();
		render_back(background_back_, mask);
		soften_head(background_back_);
		person_mask_ |= mask;
	}
}

SyntheticScene::FramePlan SyntheticScene::plan(int t) const
{
	FramePlan p;
	HandPose &right = p.hands[0];
	HandPose &left = p.hands[1];
	right.palm = basic_right(t);
	left.palm = basic_left(t);
	switch (kind_) {
	case Kind::Basic:
	case Kind::Distractor:
	case Kind::Illumination:
	case Kind::FaceTurn:
		break;
	case Kind::Crossing: {
		const double w = 2.0 * kPi * t / frames_;
		right.palm = {320.0 - 105.0 * std::cos(w), 312.0 + 8.0 * std::sin(2.0 * w)};
		left.palm = {320.0 + 105.0 * std::cos(w), 338.0 - 8.0 * std::sin(2.0 * w)};
		// Each hand passes in front once; they are far apart when the order changes.
		p.front = t < frames_ / 2 ? 0 : 1;
		break;
	}
	case Kind::Occlusion: {
		const double w = 2.0 * kPi * t / 40.0;
		left.palm = {400.0 + 6.0 * std::cos(w), 330.0 + 5.0 * std::sin(w)};
		const cv::Point2d rest(220.0, 322.0);
		// Slightly to the left of the hidden hand's centre: its thumb points that way.
		const cv::Point2d cover = left.palm + cv::Point2d(-8.0, -2.0);
		const double reach =
			smoothstep((t - 20.0) / 25.0) * (1.0 - smoothstep((t - 62.0) / 25.0));
		right.palm = rest + (cover - rest) * reach;
		right.scale = 1.0 + 0.5 * reach;
		const double own = forearm_tilt(right.palm, kRightElbow);
		const double hidden = forearm_tilt(left.palm, kLeftElbow);
		right.tilt = own + (hidden - own) * reach;
		left.tilt = hidden;
		p.front = 0;
		break;
	}
	case Kind::Still:
		if (t < 60) {
			right.palm = {215.0, 325.0};
		} else {
			const double tau = t - 60.0;
			const double start = smoothstep(tau / 20.0);
			const double w = 2.0 * kPi * tau / 50.0;
			right.palm = {215.0 + start * 30.0 * std::sin(w),
				      325.0 + start * 20.0 * (1.0 - std::cos(w))};
		}
		break;
	case Kind::Rwth:
		right.palm = recorded_right_[t];
		left.palm = recorded_left_[t];
		break;
	case Kind::Wristband:
		right.palm = wristband_right(t);
		p.wristband = true;
		if (t >= kBallFirstFrame) {
			p.ball = kBallCentre;
			p.ball_radius = kBallRadius;
			p.ball_in_front = true;
		}
		break;
	}
	if (kind_ != Kind::Occlusion) {
		right.tilt = forearm_tilt(right.palm, kRightElbow);
		left.tilt = forearm_tilt(left.palm, kLeftElbow);
	}
	if (kind_ == Kind::Illumination)
		p.gain = 1.0 + 0.2 * std::sin(2.0 * kPi * t / frames_);
	if (kind_ == Kind::FaceTurn && t >= kTurnStart && t < kTurnEnd) {
		const bool profile =
			t < kTurnStart + kTurnProfileFrames || t >= kTurnEnd - kTurnProfileFrames;
		p.view = profile ? HeadView::Profile : HeadView::Back;
	}
	if (kind_ == Kind::Distractor) {
		// A figure of eight in the space left of the head, well above the hands.
		const double w = 2.0 * kPi * t / 90.0;
		p.ball = cv::Point2d(135.0 + 85.0 * std::cos(w), 110.0 + 45.0 * std::sin(2.0 * w));
	}
	return p;
}

void SyntheticScene::render(int index, cv::Mat &bgr, SceneTruth &truth) const
{
	Buffers buffers;
	draw_frame(index, bgr, truth, nullptr, buffers);
}

void SyntheticScene::render(int index, cv::Mat &bgr, SceneTruth &truth, Buffers &buffers) const
{
	draw_frame(index, bgr, truth, nullptr, buffers);
}

cv::Mat SyntheticScene::band_mask(int index) const
{
	cv::Mat bgr, band;
	SceneTruth truth;
	Buffers buffers;
	draw_frame(index, bgr, truth, &band, buffers);
	return band; // it holds its memory when buffers go
}

void SyntheticScene::draw_frame(int index, cv::Mat &bgr, SceneTruth &truth, cv::Mat *band,
				Buffers &buffers) const
{
	if (index < 0 || index >= frames_)
		throw std::out_of_range("synthetic scene '" + name_ + "' has frames 0.." +
					std::to_string(frames_ - 1) + ", not " +
					std::to_string(index));
	const FramePlan p = plan(index);
	const cv::Mat &background = p.view == HeadView::Profile ? background_profile_
				    : p.view == HeadView::Back  ? background_back_
								: background_;
	background.copyTo(bgr);
	// The band's pixels that still show; whatever is drawn over them later clears them.
	// (Once the band is painted, they are its own mask's.)
	cv::Mat *shown = &buffers.shown;
	clear_mask(*shown, size_);

	auto paint_ball = [&] {
		const cv::Point2d centre = to_pixels(*p.ball);
		const double radius = p.ball_radius * scale_;
		const cv::Rect box =
			cv::Rect(cvFloor(centre.x - radius) - 1, cvFloor(centre.y - radius) - 1,
				 cvCeil(2 * radius) + 3, cvCeil(2 * radius) + 3) &
			cv::Rect(cv::Point(), size_);
		for (int y = box.y; y < box.y + box.height; ++y) {
			const uchar *person = person_mask_.ptr<uchar>(y);
			uchar *shown_row = shown->ptr<uchar>(y);
			cv::Vec3b *out = bgr.ptr<cv::Vec3b>(y);
			for (int x = box.x; x < box.x + box.width; ++x) {
				const cv::Point2d d = (cv::Point2d(x, y) - centre) / radius;
				const double r2 = d.dot(d);
				// Behind the person (only where the wall shows) unless in front.
				if (r2 > 1.0 || (person[x] && !p.ball_in_front))
					continue;
				// Lit from the upper left, like a ball, but kept within the skin
				// range.
				const double light =
					0.78 + 0.22 * std::sqrt(1.0 - r2) - 0.08 * (d.x + d.y);
				const std::uint32_t h =
					hash_xyz(x - cvRound(centre.x), y - cvRound(centre.y), 77);
				const cv::Vec3d grain(hash_noise(h, 0, 4.0), hash_noise(h, 1, 4.0),
						      hash_noise(h, 2, 4.0));
				out[x] = to_pixel((kSkin + grain) * light);
				shown_row[x] = 0;
			}
		}
	};
	if (p.ball && !p.ball_in_front)
		paint_ball();

	const std::array<cv::Point2d, 2> elbows{to_pixels(kRightElbow), to_pixels(kLeftElbow)};
	std::array<HandRaster, 2> hands;
	std::array<cv::Mat, 2> &sleeves = buffers.sleeves, &masks = buffers.hands;
	const int back = 1 - p.front;
	for (const int h : {back, p.front}) {
		const HandPose &pose = p.hands[h];
		// The texture tile is only big enough for hands up to kMaxHandScale.
		const double px = scale_ * std::min(pose.scale, kMaxHandScale);
		hands[h] = draw_hand(to_pixels(pose.palm), pose.tilt, px, h == 0 ? 1 : -1);
		draw_sleeve(bgr, elbows[h], hands[h], px, 21 + h, sleeves[h], buffers.cloth,
			    buffers.cuff);
		shown->setTo(0, sleeves[h]);
		if (h == 0 && p.wristband) {
			// In front of the sleeve, hiding what is behind it as the sleeve does.
			paint_band(bgr, elbows[h], hands[h], px, buffers.band);
			shown = &buffers.band;
			sleeves[h] |= *shown;
		}
		paint_hand(bgr, hands[h], skin_texture_, h == 1);
		frame_mask(hands[h], size_, masks[h]);
		shown->setTo(0, masks[h]);
	}
	// "wristband": in front of the person, forearms included; the hands never reach it.
	if (p.ball && p.ball_in_front)
		paint_ball();
	if (band != nullptr)
		*band = *shown;

	truth = SceneTruth{};
	truth.face_frontal = p.view == HeadView::Frontal;
	const cv::Point2d face_half(kFaceHalfWidth, kFaceHalfHeight);
	const cv::Point2d face_tl = to_pixels(kFaceCentre - face_half);
	const cv::Point2d face_br = to_pixels(kFaceCentre + face_half);
	truth.face = cv::Rect(cv::Point(cvRound(face_tl.x), cvRound(face_tl.y)),
			      cv::Point(cvRound(face_br.x), cvRound(face_br.y)));
	for (const int h : {0, 1}) {
		HandTruth &out = h == 0 ? truth.right : truth.left;
		out.centre = hands[h].centroid;
		const double area = cv::countNonZero(hands[h].mask);
		int visible = cv::countNonZero(masks[h]);
		if (h == back) {
			cv::bitwise_or(masks[p.front], sleeves[p.front], buffers.cover);
			cv::bitwise_and(masks[h], buffers.cover, buffers.hidden);
			const int hidden_pixels = cv::countNonZero(buffers.hidden);
			out.occluded_fraction = hidden_pixels / area;
			visible -= hidden_pixels;
		}
		out.visible = visible > 0;
	}

	if (p.gain != 1.0)
		bgr.convertTo(bgr, -1, p.gain);
	// Sensor noise, a function of the pixel and the frame index only: each byte of the hash
	// picks a step, rounded once into a table.
	static const std::array<int, 256> steps = [] {
		std::array<int, 256> t{};
		for (int b = 0; b < 256; ++b)
			t[size_t(b)] = cvRound(hash_noise(std::uint32_t(b), 0, 3.0));
		return t;
	}();
	for (int y = 0; y < bgr.rows; ++y) {
		cv::Vec3b *out = bgr.ptr<cv::Vec3b>(y);
		for (int x = 0; x < bgr.cols; ++x) {
			const std::uint32_t h = hash_xyz(x, y, index);
			for (int c = 0; c < 3; ++c)
				out[x][c] = cv::saturate_cast<uchar>(out[x][c] +
								     steps[(h >> (8 * c)) & 0xffU]);
		}
	}
}

} // namespace handtrack
