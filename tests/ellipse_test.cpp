// Ellipse parameters and the distance D(p, h) of ALGORITHM.md section 1,
// steps 6 and 8. Every expected number is worked out by hand in the comment
// next to it; none is computed with the code under test.
#include "handtrack/ellipse.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

using handtrack::Ellipse;
using handtrack::ellipse_distance;
using handtrack::ellipse_from_covariance;
using handtrack::ellipse_from_moments;
using handtrack::EllipseDistance;
using handtrack::PixelMoments;

namespace
{

constexpr double kEps = 1e-12;

// Orientation of an ellipse is defined modulo pi; compare on that circle.
double angle_gap(double a, double b)
{
	double d = std::fmod(std::abs(a - b), M_PI);
	return std::min(d, M_PI - d);
}

// Moments of a pixel set with the given mean and (population) covariance, so
// that ellipse_from_moments can be fed a covariance directly: E[x^2] = sxx + cx^2.
PixelMoments moments_of(double n, double cx, double cy, double sxx, double sxy, double syy)
{
	PixelMoments m;
	m.n = n;
	m.sx = n * cx;
	m.sy = n * cy;
	m.sxx = n * (sxx + cx * cx);
	m.syy = n * (syy + cy * cy);
	m.sxy = n * (sxy + cx * cy);
	return m;
}

} // namespace

// sxx = 9, syy = 4, sxy = 0: Lambda = |9 - 4| = 5, l1 = (13 + 5)/2 = 9, l2 = 4,
// so alpha = 3, beta = 2, and the major axis is x (theta = 0).
TEST(EllipseFromCovariance, AxisAligned)
{
	Ellipse e;
	ASSERT_TRUE(ellipse_from_covariance(10.0, 20.0, 9.0, 0.0, 4.0, 1.0, e));
	EXPECT_DOUBLE_EQ(e.cx, 10.0);
	EXPECT_DOUBLE_EQ(e.cy, 20.0);
	EXPECT_NEAR(e.alpha, 3.0, kEps);
	EXPECT_NEAR(e.beta, 2.0, kEps);
	EXPECT_NEAR(e.theta, 0.0, kEps);
}

// sxx = 4, syy = 9: the same ellipse turned a quarter: the major axis is y, and
// (-pi/2, pi/2] holds that direction as +pi/2.
TEST(EllipseFromCovariance, MajorAxisVertical)
{
	Ellipse e;
	ASSERT_TRUE(ellipse_from_covariance(0.0, 0.0, 4.0, 0.0, 9.0, 1.0, e));
	EXPECT_NEAR(e.alpha, 3.0, kEps);
	EXPECT_NEAR(e.beta, 2.0, kEps);
	EXPECT_NEAR(e.theta, M_PI / 2, kEps);
}

// sxx = syy = 5, sxy = 3: Lambda = sqrt(0 + 4*9) = 6, l1 = (10 + 6)/2 = 8,
// l2 = 2; the eigenvector of 8 solves (5 - 8) x + 3 y = 0, i.e. y = x, so the
// major axis points down-right in image coordinates: theta = +pi/4.
TEST(EllipseFromCovariance, RotatedQuarterPi)
{
	Ellipse e;
	ASSERT_TRUE(ellipse_from_covariance(1.0, 2.0, 5.0, 3.0, 5.0, 1.0, e));
	EXPECT_NEAR(e.alpha, std::sqrt(8.0), kEps);
	EXPECT_NEAR(e.beta, std::sqrt(2.0), kEps);
	EXPECT_NEAR(e.theta, M_PI / 4, kEps);
}

// The sign of sxy flips the eigenvector to y = -x: theta = -pi/4.
TEST(EllipseFromCovariance, RotatedMinusQuarterPi)
{
	Ellipse e;
	ASSERT_TRUE(ellipse_from_covariance(0.0, 0.0, 5.0, -3.0, 5.0, 1.0, e));
	EXPECT_NEAR(e.alpha, std::sqrt(8.0), kEps);
	EXPECT_NEAR(e.beta, std::sqrt(2.0), kEps);
	EXPECT_NEAR(e.theta, -M_PI / 4, kEps);
}

// Built as R(30 deg) diag(16, 4) R^T: with c = sqrt(3)/2, s = 1/2,
// sxx = 16 c^2 + 4 s^2 = 13, syy = 16 s^2 + 4 c^2 = 7, sxy = 12 c s = 3 sqrt(3).
// Check by the thesis' formulas: Lambda = sqrt(36 + 4*27) = 12, l1 = 16, l2 = 4.
TEST(EllipseFromCovariance, RotatedSixthPi)
{
	Ellipse e;
	ASSERT_TRUE(ellipse_from_covariance(0.0, 0.0, 13.0, 3.0 * std::sqrt(3.0), 7.0, 1.0, e));
	EXPECT_NEAR(e.alpha, 4.0, 1e-12);
	EXPECT_NEAR(e.beta, 2.0, 1e-12);
	EXPECT_NEAR(e.theta, M_PI / 6, 1e-12);
}

// The axes scale linearly with the scale factor (the default preset uses 2).
TEST(EllipseFromCovariance, ScaleFactor)
{
	Ellipse e;
	ASSERT_TRUE(ellipse_from_covariance(0.0, 0.0, 9.0, 0.0, 4.0, 2.0, e));
	EXPECT_NEAR(e.alpha, 6.0, kEps);
	EXPECT_NEAR(e.beta, 4.0, kEps);
	EXPECT_NEAR(e.theta, 0.0, kEps);
}

// A single pixel has no spread: both axes are clamped to min_axis.
TEST(EllipseFromCovariance, DegenerateAxesClamped)
{
	Ellipse e;
	ASSERT_TRUE(ellipse_from_covariance(3.0, 4.0, 0.0, 0.0, 0.0, 1.0, e, 0.5));
	EXPECT_DOUBLE_EQ(e.alpha, 0.5);
	EXPECT_DOUBLE_EQ(e.beta, 0.5);
	EXPECT_DOUBLE_EQ(e.theta, 0.0);
}

// A filled w x h rectangle of integer pixels: x takes w consecutive values,
// whose variance is (w^2 - 1)/12; w = 7 gives 4, h = 5 gives 2. The mean of
// x = 10..16 is 13, of y = 20..24 is 22.
TEST(EllipseFromMoments, FilledRectangle)
{
	PixelMoments m;
	for (int y = 20; y < 25; ++y)
		for (int x = 10; x < 17; ++x)
			m.add(x, y);
	Ellipse e;
	ASSERT_TRUE(ellipse_from_moments(m, 1.0, e));
	EXPECT_NEAR(e.cx, 13.0, kEps);
	EXPECT_NEAR(e.cy, 22.0, kEps);
	EXPECT_NEAR(e.alpha, 2.0, 1e-9);
	EXPECT_NEAR(e.beta, std::sqrt(2.0), 1e-9);
	EXPECT_NEAR(e.theta, 0.0, 1e-9);
}

// A tall rectangle (w = 5, h = 7): the same axes, major axis vertical.
TEST(EllipseFromMoments, TallRectangle)
{
	PixelMoments m;
	for (int y = 0; y < 7; ++y)
		for (int x = 0; x < 5; ++x)
			m.add(x, y);
	Ellipse e;
	ASSERT_TRUE(ellipse_from_moments(m, 1.0, e));
	EXPECT_NEAR(e.cx, 2.0, kEps);
	EXPECT_NEAR(e.cy, 3.0, kEps);
	EXPECT_NEAR(e.alpha, 2.0, 1e-9);
	EXPECT_NEAR(e.beta, std::sqrt(2.0), 1e-9);
	EXPECT_NEAR(angle_gap(e.theta, M_PI / 2), 0.0, 1e-9);
	EXPECT_GT(e.theta, -M_PI / 2); // the documented range (-pi/2, pi/2]
	EXPECT_LE(e.theta, M_PI / 2);
}

// Four pixels around (50, 50): (+-3, +-3) on the diagonal and (1, -1),
// (-1, 1) across it. sxx = syy = (9+9+1+1)/4 = 5, sxy = (9+9-1-1)/4 = 4:
// Lambda = 8, l1 = 9, l2 = 1, major axis along (1, 1).
TEST(EllipseFromMoments, RotatedPixelSet)
{
	PixelMoments m;
	m.add(53, 53);
	m.add(47, 47);
	m.add(51, 49);
	m.add(49, 51);
	Ellipse e;
	ASSERT_TRUE(ellipse_from_moments(m, 1.0, e));
	EXPECT_NEAR(e.cx, 50.0, kEps);
	EXPECT_NEAR(e.cy, 50.0, kEps);
	EXPECT_NEAR(e.alpha, 3.0, 1e-9);
	EXPECT_NEAR(e.beta, 1.0, 1e-9);
	EXPECT_NEAR(e.theta, M_PI / 4, 1e-9);
}

// Pixels on one diagonal line (i, i), i = 0..4: variance 2 along each axis
// and covariance 2, so l1 = 4, l2 = 0: alpha = 2, beta clamped to min_axis.
TEST(EllipseFromMoments, LineClampsMinorAxis)
{
	PixelMoments m;
	for (int i = 0; i < 5; ++i)
		m.add(i, i);
	Ellipse e;
	ASSERT_TRUE(ellipse_from_moments(m, 1.0, e, 0.5));
	EXPECT_NEAR(e.alpha, 2.0, 1e-9);
	EXPECT_DOUBLE_EQ(e.beta, 0.5);
	EXPECT_NEAR(e.theta, M_PI / 4, 1e-9);
}

TEST(EllipseFromMoments, ScaleFactorAndEmptySet)
{
	PixelMoments m;
	for (int y = 20; y < 25; ++y)
		for (int x = 10; x < 17; ++x)
			m.add(x, y);
	Ellipse e;
	ASSERT_TRUE(ellipse_from_moments(m, 2.0, e));
	EXPECT_NEAR(e.alpha, 4.0, 1e-9); // 2 x 2
	EXPECT_NEAR(e.beta, 2.0 * std::sqrt(2.0), 1e-9);

	PixelMoments none;
	EXPECT_FALSE(ellipse_from_moments(none, 1.0, e));
}

// PixelMoments::add(other) must be the moments of the union.
TEST(PixelMomentsTest, MergeIsUnion)
{
	PixelMoments a, b;
	a.add(1, 2);
	a.add(3, 4);
	b.add(5, 6);
	a.add(b);
	EXPECT_DOUBLE_EQ(a.n, 3.0);
	EXPECT_DOUBLE_EQ(a.sx, 9.0);                // 1 + 3 + 5
	EXPECT_DOUBLE_EQ(a.sy, 12.0);               // 2 + 4 + 6
	EXPECT_DOUBLE_EQ(a.sxx, 35.0);              // 1 + 9 + 25
	EXPECT_DOUBLE_EQ(a.syy, 56.0);              // 4 + 16 + 36
	EXPECT_DOUBLE_EQ(a.sxy, 2.0 + 12.0 + 30.0); // 44
}

// The eigen-solver path and the thesis' closed form are two independent
// derivations of the same ellipse; they must agree on any covariance whose
// eigenvalues are distinct enough for the angle to be defined.
TEST(EllipseFromMoments, AgreesWithClosedFormOnRandomCovariances)
{
	std::mt19937 rng(12345);
	std::uniform_real_distribution<double> pos(-100.0, 400.0), axis(0.5, 30.0),
		ang(-M_PI, M_PI);
	int checked = 0;
	for (int i = 0; i < 500; ++i) {
		const double a = axis(rng), b = axis(rng), t = ang(rng);
		if (std::abs(a - b) < 0.05)
			continue;
		const double c = std::cos(t), s = std::sin(t);
		const double l1 = a * a, l2 = b * b;
		const double sxx = l1 * c * c + l2 * s * s;
		const double syy = l1 * s * s + l2 * c * c;
		const double sxy = (l1 - l2) * c * s;
		const double cx = pos(rng), cy = pos(rng);

		Ellipse from_m, from_c;
		ASSERT_TRUE(ellipse_from_moments(moments_of(1000.0, cx, cy, sxx, sxy, syy), 1.5,
						 from_m));
		ASSERT_TRUE(ellipse_from_covariance(cx, cy, sxx, sxy, syy, 1.5, from_c));
		EXPECT_NEAR(from_m.cx, from_c.cx, 1e-9);
		EXPECT_NEAR(from_m.cy, from_c.cy, 1e-9);
		// Raw moments lose a little precision far from the origin.
		EXPECT_NEAR(from_m.alpha, from_c.alpha, 1e-5);
		EXPECT_NEAR(from_m.beta, from_c.beta, 1e-5);
		EXPECT_LT(angle_gap(from_m.theta, from_c.theta), 1e-5) << "i=" << i;
		// And both recover the construction: axes 1.5 a, 1.5 b, angle t (mod pi).
		EXPECT_NEAR(from_c.alpha, 1.5 * std::max(a, b), 1e-9);
		EXPECT_NEAR(from_c.beta, 1.5 * std::min(a, b), 1e-9);
		const double major = a > b ? t : t + M_PI / 2;
		EXPECT_LT(angle_gap(from_c.theta, major), 1e-6) << "i=" << i;
		++checked;
	}
	EXPECT_GT(checked, 400);
}

// D for h = (10, 20, 3, 2, 0): u = (x - 10)/3, v = (y - 20)/2.
TEST(EllipseDistanceTest, AxisAlignedPoints)
{
	const Ellipse h{10.0, 20.0, 3.0, 2.0, 0.0};
	EXPECT_NEAR(ellipse_distance(h, 10.0, 20.0), 0.0, kEps); // centre
	EXPECT_NEAR(ellipse_distance(h, 13.0, 20.0), 1.0, kEps); // end of major axis
	EXPECT_NEAR(ellipse_distance(h, 7.0, 20.0), 1.0, kEps);
	EXPECT_NEAR(ellipse_distance(h, 10.0, 22.0), 1.0, kEps); // end of minor axis
	EXPECT_NEAR(ellipse_distance(h, 10.0, 18.0), 1.0, kEps);
	EXPECT_NEAR(ellipse_distance(h, 16.0, 20.0), 2.0, kEps);            // u = 2
	EXPECT_NEAR(ellipse_distance(h, 10.0, 24.0), 2.0, kEps);            // v = 2
	EXPECT_NEAR(ellipse_distance(h, 11.5, 21.0), std::sqrt(0.5), kEps); // u = v = 0.5
	// u = 6/3 = 2, v = 3/2 = 1.5: D = sqrt(4 + 2.25) = 2.5.
	EXPECT_NEAR(ellipse_distance(h, 16.0, 23.0), 2.5, kEps);
}

// theta = pi/2 swaps the roles: the major axis is vertical.
TEST(EllipseDistanceTest, QuarterTurn)
{
	const Ellipse h{10.0, 20.0, 3.0, 2.0, M_PI / 2};
	EXPECT_NEAR(ellipse_distance(h, 10.0, 23.0), 1.0, kEps);
	EXPECT_NEAR(ellipse_distance(h, 12.0, 20.0), 1.0, kEps);
	EXPECT_NEAR(ellipse_distance(h, 13.0, 20.0), 1.5, kEps); // v = 3/2
}

// h = (0, 0, 2 sqrt 2, sqrt 2, pi/4). (2, 2) lies on the major axis at
// distance 2 sqrt 2 (D = 1); (-1, 1) on the minor axis at sqrt 2 (D = 1).
// (3, 1): u = (3 + 1)/sqrt 2 / (2 sqrt 2) = 1, v = (-3 + 1)/sqrt 2 / sqrt 2 = -1,
// D = sqrt 2.
TEST(EllipseDistanceTest, RotatedEllipse)
{
	const Ellipse h{0.0, 0.0, 2.0 * std::sqrt(2.0), std::sqrt(2.0), M_PI / 4};
	EXPECT_NEAR(ellipse_distance(h, 2.0, 2.0), 1.0, 1e-12);
	EXPECT_NEAR(ellipse_distance(h, -2.0, -2.0), 1.0, 1e-12);
	EXPECT_NEAR(ellipse_distance(h, -1.0, 1.0), 1.0, 1e-12);
	EXPECT_NEAR(ellipse_distance(h, 1.0, -1.0), 1.0, 1e-12);
	EXPECT_NEAR(ellipse_distance(h, 3.0, 1.0), std::sqrt(2.0), 1e-12);
	EXPECT_NEAR(ellipse_distance(h, 4.0, 4.0), 2.0, 1e-12);
	// The precomputed form gives the square.
	EXPECT_NEAR(EllipseDistance(h).squared(3.0, 1.0), 2.0, 1e-12);
	// A point on the x axis at 2: u = sqrt 2 / (2 sqrt 2) = 1/2,
	// v = -sqrt 2 / sqrt 2 = -1, D^2 = 1.25.
	EXPECT_NEAR(EllipseDistance(h).squared(2.0, 0.0), 1.25, 1e-12);
}
