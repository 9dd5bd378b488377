// Ellipse statistics of a pixel set and the thesis' pixel-to-hypothesis
// distance D(p, h) (ALGORITHM.md section 1, steps 6 and 8).
#pragma once

#include "handtrack/types.hpp"

namespace handtrack
{

// First and second raw moments of a pixel set: everything an ellipse needs.
struct PixelMoments {
	double n = 0.0;
	double sx = 0.0, sy = 0.0;
	double sxx = 0.0, sxy = 0.0, syy = 0.0;

	void add(double x, double y)
	{
		n += 1.0;
		sx += x;
		sy += y;
		sxx += x * x;
		sxy += x * y;
		syy += y * y;
	}
	void add(const PixelMoments &o)
	{
		n += o.n;
		sx += o.sx;
		sy += o.sy;
		sxx += o.sxx;
		sxy += o.sxy;
		syy += o.syy;
	}
};

// Centre = mean; axes = scale x sqrt of the covariance eigenvalues (Eigen's
// self-adjoint solver); theta = orientation of the major eigenvector, in
// (-pi/2, pi/2]. Returns false for fewer than one pixel. Degenerate axes are
// clamped to min_axis so that D stays finite.
bool ellipse_from_moments(const PixelMoments &m, double scale, Ellipse &out, double min_axis = 0.5);

// Closed form of the same ellipse, as the thesis writes it (Lambda, l1, l2);
// kept as an independent oracle for ellipse_from_moments.
bool ellipse_from_covariance(double cx, double cy, double sxx, double sxy, double syy, double scale,
			     Ellipse &out, double min_axis = 0.5);

// D(p, h): < 1 inside, = 1 on the boundary, > 1 outside.
double ellipse_distance(const Ellipse &h, double x, double y);

// Precomputed form for per-pixel loops.
struct EllipseDistance {
	double cx, cy, c, s, inv_a, inv_b;
	explicit EllipseDistance(const Ellipse &h);
	double squared(double x, double y) const
	{
		const double dx = x - cx, dy = y - cy;
		const double u = (dx * c + dy * s) * inv_a;
		const double v = (-dx * s + dy * c) * inv_b;
		return u * u + v * v;
	}
};

} // namespace handtrack
