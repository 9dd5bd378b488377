// The feature extractor (hand_features.hpp). Expected values are worked out by
// hand: YCrCb from the BT.601 formulas of OpenCV's cvtColor documentation
// (Y = 0.299 R + 0.587 G + 0.114 B, Cr = (R - Y) 0.713 + 128,
// Cb = (B - Y) 0.564 + 128), LBP codes from the bit definitions in lbp.hpp.
#include "handtrack/hand_features.hpp"

#include "test_data.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <random>
#include <vector>

using handtrack::FeatureExtractor;
using handtrack::FeatureForm;
using handtrack::FeatureSpec;
using handtrack::LbpVariant;

namespace
{

FeatureSpec spec(LbpVariant lbp, FeatureForm form, bool skin)
{
	FeatureSpec s;
	s.lbp = lbp;
	s.form = form;
	s.skin_filter = skin;
	return s;
}

std::vector<float> compute(FeatureExtractor &fx, const cv::Mat &bgr, const cv::Rect &box,
			   bool *ok = nullptr)
{
	std::vector<float> out(size_t(fx.length()), -1.0f);
	const bool r = fx.compute(bgr, box, out.data());
	if (ok)
		*ok = r;
	return out;
}

// 1.0 at bin `at`, 0 elsewhere, over 256 bins from first.
void expect_single_bin(const float *first, int at)
{
	for (int b = 0; b < 256; ++b)
		EXPECT_EQ(first[b], b == at ? 1.0f : 0.0f) << "bin " << b;
}

// Grey (R = G = B): Y = R, Cr = Cb = 128, outside Cr >= 133: never skin.
const cv::Scalar kGrey100(100, 100, 100);
// A skin tone, BGR (120, 150, 200): Y = 59.8 + 88.05 + 13.68 = 161.53,
// Cr = 38.47 x 0.713 + 128 = 155.4, Cb = -41.53 x 0.564 + 128 = 104.6: inside
// both ranges; grey 162 > 100.
const cv::Scalar kSkinTone(120, 150, 200);

} // namespace

TEST(HandFeaturesNames, LengthsDescribeAndParse)
{
	EXPECT_EQ(handtrack::feature_length(spec(LbpVariant::Extended, FeatureForm::Image, true)),
		  1200);
	EXPECT_EQ(handtrack::feature_length(spec(LbpVariant::Extended, FeatureForm::Local, true)),
		  1024);
	EXPECT_EQ(handtrack::feature_length(spec(LbpVariant::Uniform, FeatureForm::Global, false)),
		  256);
	EXPECT_EQ(handtrack::describe(spec(LbpVariant::Extended, FeatureForm::Global, true)),
		  "elbp-global-skin");
	EXPECT_EQ(handtrack::describe(spec(LbpVariant::Extended, FeatureForm::Global, false)),
		  "elbp-global-noskin");
	EXPECT_EQ(handtrack::describe(spec(LbpVariant::Original, FeatureForm::Local, false)),
		  "olbp-local-noskin");
	EXPECT_EQ(handtrack::describe(spec(LbpVariant::Uniform, FeatureForm::Image, true)),
		  "ulbp-image-skin");

	for (FeatureForm f : {FeatureForm::Image, FeatureForm::Local, FeatureForm::Global}) {
		FeatureForm back = FeatureForm::Image;
		ASSERT_TRUE(handtrack::parse_feature_form(handtrack::to_string(f), back));
		EXPECT_EQ(back, f);
	}
	EXPECT_EQ(handtrack::to_string(FeatureForm::Image), "image");
	EXPECT_EQ(handtrack::to_string(FeatureForm::Local), "local");
	EXPECT_EQ(handtrack::to_string(FeatureForm::Global), "global");
	FeatureForm untouched = FeatureForm::Local;
	for (const char *bad : {"", "Global", "globals", "hist", "local "})
		EXPECT_FALSE(handtrack::parse_feature_form(bad, untouched)) << bad;
	EXPECT_EQ(untouched, FeatureForm::Local);
}

TEST(HandFeaturesSkinRule, BoundsAreInclusive)
{
	// BGR colour, then (Y, Cr, Cb) by the formulas above, each within 0.35 of
	// the integer it rounds to, and skin or not.
	struct Case {
		cv::Vec3b bgr;
		bool skin;
	};
	const Case cases[] = {
		// Y = 0.587 x 37 + 0.299 x 41 = 33.98; Cr = 7.02 x 0.713 + 128 = 133.0;
		// Cb = -33.98 x 0.564 + 128 = 108.8: Cr at its lower bound.
		{{0, 37, 41}, true},
		// Y = 23.48 + 149.69 + 76.25 = 249.41; Cr = 5.59 x 0.713 + 128 = 132.0;
		// Cb = 103.5: Cr one below.
		{{206, 255, 255}, false},
		// Y = 0.299 x 90 = 26.91; Cr = 63.09 x 0.713 + 128 = 173.0; Cb = 112.8:
		// Cr at its upper bound.
		{{0, 0, 90}, true},
		// Y = 12.08 + 102.14 + 76.25 = 190.47; Cr = 64.53 x 0.713 + 128 = 174.0;
		// Cb = 80.4: Cr one above.
		{{106, 174, 255}, false},
		// Y = 59.87 + 30.50 = 90.37; Cb = -90.37 x 0.564 + 128 = 77.0;
		// Cr = 136.3: Cb at its lower bound.
		{{0, 102, 102}, true},
		// Y = 17.21 + 149.69 + 76.25 = 243.14; Cb = -92.14 x 0.564 + 128 = 76.0;
		// Cr = 136.5: Cb one below.
		{{151, 255, 255}, false},
		// Y = 0.456 + 5.382 = 5.84; Cb = -1.84 x 0.564 + 128 = 127.0 (126.96);
		// Cr = 136.7: Cb at its upper bound.
		{{4, 0, 18}, true},
		// Y = 3.08 + 23.92 = 27.0; Cb = 0.0 x 0.564 + 128 = 128.0; Cr = 165.8:
		// Cb one above.
		{{27, 0, 80}, false},
		// Grey: Cr = Cb = 128.
		{{100, 100, 100}, false},
	};
	cv::Mat bgr(1, int(std::size(cases)), CV_8UC3);
	for (size_t i = 0; i < std::size(cases); ++i)
		bgr.at<cv::Vec3b>(0, int(i)) = cases[i].bgr;
	cv::Mat mask;
	handtrack::skin_rule_mask(bgr, mask);
	ASSERT_EQ(mask.type(), CV_8UC1);
	ASSERT_EQ(mask.size(), bgr.size());
	for (size_t i = 0; i < std::size(cases); ++i)
		EXPECT_EQ(mask.at<uchar>(0, int(i)), cases[i].skin ? 255 : 0)
			<< "case " << i << " BGR " << cases[i].bgr;
}

// Every colour there is, 4096 x 4096 pixels: our fixed-point rule against cvtColor and
// inRange.
TEST(HandFeaturesSkinRule, EveryColourEqualsOpenCvsConversionAndRange)
{
	cv::Mat bgr(4096, 4096, CV_8UC3);
	for (int y = 0; y < bgr.rows; ++y) {
		auto *row = bgr.ptr<cv::Vec3b>(y);
		for (int x = 0; x < bgr.cols; ++x) {
			const int i = y * bgr.cols + x;
			row[x] = cv::Vec3b(uchar(i & 255), uchar((i >> 8) & 255), uchar(i >> 16));
		}
	}
	cv::Mat ours, theirs;
	handtrack::skin_rule_mask(bgr, ours);
	handtrack::skin_rule_mask_opencv(bgr, theirs);
	ASSERT_EQ(ours.type(), CV_8UC1);
	EXPECT_EQ(cv::countNonZero(ours != theirs), 0);
	// Not a vacuous rule: a sizeable share of colours is skin.
	EXPECT_GT(cv::countNonZero(ours), 100000);
	EXPECT_THROW(handtrack::skin_rule_mask(cv::Mat(2, 2, CV_8UC1), ours),
		     std::invalid_argument);
}

// Every neighbour equals the centre, so every bit is set (s(x) = 1 for x >= 0):
// OLBP and ELBP code 255. The crop is 40x30 (no blur, no resampling) or a
// larger constant region (blur and resize keep a constant).
TEST(HandFeaturesCompute, ConstantGreyGivesCode255InEveryForm)
{
	const cv::Mat image(90, 120, CV_8UC3, kGrey100);
	for (const cv::Rect box : {cv::Rect(10, 20, 40, 30), cv::Rect(0, 0, 120, 90)}) {
		SCOPED_TRACE(testing::Message() << "box " << box);
		FeatureExtractor global(spec(LbpVariant::Original, FeatureForm::Global, false));
		expect_single_bin(compute(global, image, box).data(), 255);
		EXPECT_EQ(cv::countNonZero(global.patch_codes() != 255), 0);
		EXPECT_EQ(global.patch_codes().size(), cv::Size(40, 30));

		FeatureExtractor local(spec(LbpVariant::Original, FeatureForm::Local, false));
		const std::vector<float> l = compute(local, image, box);
		for (int q = 0; q < 4; ++q) {
			SCOPED_TRACE(testing::Message() << "quadrant " << q);
			expect_single_bin(l.data() + q * 256, 255);
		}

		FeatureExtractor img(spec(LbpVariant::Original, FeatureForm::Image, false));
		const std::vector<float> i = compute(img, image, box);
		ASSERT_EQ(i.size(), 1200u);
		for (float v : i)
			ASSERT_EQ(v, 255.0f);

		FeatureExtractor elbp(spec(LbpVariant::Extended, FeatureForm::Global, false));
		expect_single_bin(compute(elbp, image, box).data(), 255);
	}
}

// ULBP labels uniform patterns 0..57 in increasing code order; 255 is the
// largest uniform code (0 transitions), so its label is 57.
TEST(HandFeaturesCompute, ConstantGreyUniformLandsInLabel57)
{
	const cv::Mat image(30, 40, CV_8UC3, kGrey100);
	FeatureExtractor fx(spec(LbpVariant::Uniform, FeatureForm::Global, false));
	expect_single_bin(compute(fx, image, cv::Rect(0, 0, 40, 30)).data(), 57);
}

// With the skin filter on a colour that is not skin nothing is counted: every
// form is all zeros (the box itself is valid).
TEST(HandFeaturesCompute, NonSkinColourWithSkinFilterGivesZeros)
{
	const cv::Mat image(30, 40, CV_8UC3, kGrey100);
	for (FeatureForm form : {FeatureForm::Image, FeatureForm::Local, FeatureForm::Global}) {
		FeatureExtractor fx(spec(LbpVariant::Original, form, true));
		bool ok = false;
		const std::vector<float> v = compute(fx, image, cv::Rect(0, 0, 40, 30), &ok);
		EXPECT_TRUE(ok);
		for (float x : v)
			ASSERT_EQ(x, 0.0f) << handtrack::to_string(form);
		EXPECT_EQ(cv::countNonZero(fx.patch_skin()), 0);
	}
}

// Left half (x < 20) grey 100, not skin; right half the skin tone, grey 162.
// OLBP: the left half's neighbours are all >= their centre (equal, or 162 at
// the boundary): 255. The right half is 255 except column 20, whose left
// neighbours (p = 3, 4, 5: dx = -1) are 100 < 162: 255 - 8 - 16 - 32 = 199.
// So the skin half holds 30 codes 199 and 570 codes 255; unfiltered, the 1200
// pixels hold the same 30 codes 199.
TEST(HandFeaturesCompute, SkinFilterCountsOnlyTheSkinHalf)
{
	cv::Mat image(30, 40, CV_8UC3, kGrey100);
	image(cv::Rect(20, 0, 20, 30)).setTo(kSkinTone);
	const cv::Rect box(0, 0, 40, 30);

	FeatureExtractor skin(spec(LbpVariant::Original, FeatureForm::Global, true));
	const std::vector<float> g = compute(skin, image, box);
	EXPECT_EQ(cv::countNonZero(skin.patch_skin()), 600);
	EXPECT_EQ(cv::countNonZero(skin.patch_skin()(cv::Rect(20, 0, 20, 30))), 600);
	for (int b = 0; b < 256; ++b) {
		const float want = b == 199 ? 30.0f / 600 : b == 255 ? 570.0f / 600 : 0.0f;
		EXPECT_FLOAT_EQ(g[size_t(b)], want) << "bin " << b;
	}

	FeatureExtractor all(spec(LbpVariant::Original, FeatureForm::Global, false));
	const std::vector<float> u = compute(all, image, box);
	EXPECT_FLOAT_EQ(u[199], 30.0f / 1200);
	EXPECT_FLOAT_EQ(u[255], 1170.0f / 1200);

	// Quadrants: top-left, top-right, bottom-left, bottom-right; the left ones
	// have no skin, the right ones 15 codes 199 and 285 codes 255 each.
	FeatureExtractor local(spec(LbpVariant::Original, FeatureForm::Local, true));
	const std::vector<float> l = compute(local, image, box);
	for (int q = 0; q < 4; ++q) {
		const bool right = q % 2 == 1;
		for (int b = 0; b < 256; ++b) {
			float want = 0.0f;
			if (right && b == 199)
				want = 15.0f / 300;
			else if (right && b == 255)
				want = 285.0f / 300;
			EXPECT_FLOAT_EQ(l[size_t(q * 256 + b)], want)
				<< "quadrant " << q << " bin " << b;
		}
	}

	FeatureExtractor img(spec(LbpVariant::Original, FeatureForm::Image, true));
	const std::vector<float> i = compute(img, image, box);
	for (int y = 0; y < 30; ++y)
		for (int x = 0; x < 40; ++x) {
			const float want = x < 20 ? 0.0f : x == 20 ? 199.0f : 255.0f;
			ASSERT_EQ(i[size_t(y * 40 + x)], want) << "x " << x << " y " << y;
		}
}

TEST(HandFeaturesCompute, BoxIsClippedAndAnEmptyBoxGivesZeros)
{
	cv::Mat image(30, 40, CV_8UC3, kGrey100);
	image(cv::Rect(20, 0, 20, 30)).setTo(kSkinTone);
	FeatureExtractor fx(spec(LbpVariant::Original, FeatureForm::Global, false));
	const std::vector<float> whole = compute(fx, image, cv::Rect(0, 0, 40, 30));
	bool ok = false;
	// Clipped to the whole image.
	EXPECT_EQ(compute(fx, image, cv::Rect(-10, -5, 60, 50), &ok), whole);
	EXPECT_TRUE(ok);
	for (const cv::Rect outside :
	     {cv::Rect(40, 0, 10, 10), cv::Rect(-20, -20, 10, 10), cv::Rect(5, 5, 0, 8)}) {
		const std::vector<float> v = compute(fx, image, outside, &ok);
		EXPECT_FALSE(ok) << outside;
		for (float x : v)
			ASSERT_EQ(x, 0.0f) << outside;
	}
}

// The scratch buffers are views of larger, reused images: what an earlier,
// larger crop left in them must not reach a later crop (the blur's borders
// replicate the crop's own edge pixels). A reused extractor gives what a fresh
// one gives.
TEST(HandFeaturesCompute, ReusedExtractorMatchesAFreshOne)
{
	cv::Mat image(240, 320, CV_8UC3);
	cv::RNG rng(11);
	rng.fill(image, cv::RNG::UNIFORM, 0, 256);
	cv::GaussianBlur(image, image, cv::Size(0, 0), 1.5); // codes not pure noise
	const FeatureSpec s = spec(LbpVariant::Extended, FeatureForm::Image, false);
	FeatureExtractor reused(s);
	std::vector<float> warm(1200);
	ASSERT_TRUE(reused.compute(image, cv::Rect(0, 0, 320, 240), warm.data()));
	for (const cv::Rect box : {cv::Rect(100, 80, 160, 120), cv::Rect(7, 9, 90, 33),
				   cv::Rect(50, 50, 40, 30), cv::Rect(200, 10, 13, 7)}) {
		FeatureExtractor fresh(s);
		EXPECT_EQ(compute(reused, image, box), compute(fresh, image, box)) << box;
	}
}

// After a warm-up at the largest box, smaller boxes (downscaled, exact, or
// upscaled) reuse every scratch image: no pointer moves.
TEST(HandFeaturesCompute, SteadyStateDoesNotReallocate)
{
	cv::Mat image(240, 320, CV_8UC3);
	cv::RNG rng(7);
	rng.fill(image, cv::RNG::UNIFORM, 0, 256);
	image(cv::Rect(40, 40, 120, 90)).setTo(kSkinTone);
	for (FeatureForm form : {FeatureForm::Image, FeatureForm::Local, FeatureForm::Global}) {
		FeatureExtractor fx(spec(LbpVariant::Extended, form, true));
		std::vector<float> out(size_t(fx.length()));
		ASSERT_TRUE(fx.compute(image, cv::Rect(10, 10, 200, 150), out.data()));
		const auto warm = fx.scratch_data();
		for (const uchar *p : warm)
			ASSERT_NE(p, nullptr);
		for (const cv::Rect box : {cv::Rect(0, 0, 200, 150), cv::Rect(30, 30, 150, 100),
					   cv::Rect(100, 100, 40, 30), cv::Rect(5, 5, 20, 10),
					   cv::Rect(0, 0, 41, 150), cv::Rect(200, 0, 120, 40)}) {
			ASSERT_TRUE(fx.compute(image, box, out.data()));
			EXPECT_EQ(fx.scratch_data(), warm)
				<< handtrack::to_string(form) << " " << box;
		}
	}
}

// The 40x30 grey and skin patches of box, composed here from OpenCV's calls and the header's
// stated blur (sigma 0.5 sqrt(s^2 - 1) per downscaled axis, +-3 sigma), independently of
// either kernel set of the extractor.
static void opencv_patches(const cv::Mat &bgr, const cv::Rect &box, cv::Mat &grey_patch,
			   cv::Mat &skin_patch)
{
	const cv::Mat crop = bgr(box & cv::Rect(0, 0, bgr.cols, bgr.rows));
	auto sigma = [](double s) { return s > 1.0 ? 0.5 * std::sqrt(s * s - 1.0) : 0.0; };
	auto side = [](double g) { return g > 0.0 ? 2 * int(std::ceil(3.0 * g)) + 1 : 1; };
	const double sx = sigma(crop.cols / double(handtrack::kPatchWidth));
	const double sy = sigma(crop.rows / double(handtrack::kPatchHeight));
	cv::Mat grey, blurred;
	cv::cvtColor(crop, grey, cv::COLOR_BGR2GRAY);
	if (sx > 0.0 || sy > 0.0)
		cv::GaussianBlur(grey, blurred, cv::Size(side(sx), side(sy)), sx, sy,
				 cv::BORDER_REPLICATE | cv::BORDER_ISOLATED);
	else
		blurred = grey;
	const cv::Size patch(handtrack::kPatchWidth, handtrack::kPatchHeight);
	cv::resize(blurred, grey_patch, patch, 0, 0, cv::INTER_AREA);
	cv::Mat colour;
	cv::resize(crop, colour, patch, 0, 0, cv::INTER_AREA);
	handtrack::skin_rule_mask_opencv(colour, skin_patch);
}

// The fast kernels' features equal the reference's (OpenCV's calls), bit for bit, on real
// frames: crops from 3 pixels a side to most of a frame, shrunk, enlarged and mixed, every
// form, with and without the skin filter. The patches also equal OpenCV's calls composed in
// the test, so that neither kernel set can drift with the other.
TEST(HandFeaturesCompute, FastKernelsEqualOpenCvsOnRealFrames)
{
	using handtrack::Kernels;
	int frames = 0, compared = 0;
	std::mt19937 rng(29);
	const int trials = handtrack::test::emulated() ? 15 : 60;
	handtrack::test::for_eval_frames({0, 40}, [&](const std::string &clip, int index,
						      const cv::Mat &full) {
		cv::Mat bgr;
		cv::resize(full, bgr, cv::Size(320, 240), 0, 0, cv::INTER_AREA);
		for (int trial = 0; trial < trials; ++trial) {
			const FeatureSpec s =
				spec(trial % 3 ? LbpVariant::Extended : LbpVariant::Original,
				     FeatureForm(trial % 3), trial % 4 != 0);
			FeatureExtractor fast(s, Kernels::Fast), reference(s, Kernels::Reference);
			const int w = std::uniform_int_distribution<int>(3, 300)(rng);
			const int h = std::uniform_int_distribution<int>(3, 220)(rng);
			const cv::Rect box(
				std::uniform_int_distribution<int>(-10, 320 - w / 2)(rng),
				std::uniform_int_distribution<int>(-10, 240 - h / 2)(rng), w, h);
			bool inside = false;
			const std::vector<float> a = compute(fast, bgr, box, &inside);
			const std::vector<float> b = compute(reference, bgr, box);
			ASSERT_EQ(a, b) << clip << " frame " << index << " " << box << " "
					<< handtrack::describe(s);
			++compared;
			if (!inside)
				continue; // all zeros, no patch made
			EXPECT_EQ(cv::countNonZero(fast.patch_grey() != reference.patch_grey()), 0)
				<< clip << " frame " << index << " " << box;
			if (s.skin_filter) {
				EXPECT_EQ(cv::countNonZero(fast.patch_skin() !=
							   reference.patch_skin()),
					  0);
			}
			cv::Mat grey_patch, skin_patch;
			opencv_patches(bgr, box, grey_patch, skin_patch);
			EXPECT_EQ(cv::countNonZero(fast.patch_grey() != grey_patch), 0)
				<< clip << " frame " << index << " " << box << " (OpenCV composed)";
			if (s.skin_filter) {
				EXPECT_EQ(cv::countNonZero(fast.patch_skin() != skin_patch), 0)
					<< clip << " frame " << index << " " << box;
			}
		}
		++frames;
	});
	if (frames == 0)
		GTEST_SKIP() << "no eval clips under " << handtrack::test::data_dir()
			     << "/eval/clips";
	EXPECT_EQ(compared, frames * trials);
}
