#include "handtrack/ellipse.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>

namespace handtrack
{

namespace
{

void clamp_axes(Ellipse &e, double min_axis)
{
	e.alpha = std::max(e.alpha, min_axis);
	e.beta = std::max(e.beta, min_axis);
}

// theta into (-pi/2, pi/2]: an ellipse is symmetric under a half turn.
double normalise_angle(double t)
{
	while (t > M_PI / 2)
		t -= M_PI;
	while (t <= -M_PI / 2)
		t += M_PI;
	return t;
}

} // namespace

bool ellipse_from_moments(const PixelMoments &m, double scale, Ellipse &out, double min_axis)
{
	if (m.n < 1.0)
		return false;
	const double cx = m.sx / m.n, cy = m.sy / m.n;
	const double sxx = std::max(0.0, m.sxx / m.n - cx * cx);
	const double syy = std::max(0.0, m.syy / m.n - cy * cy);
	const double sxy = m.sxy / m.n - cx * cy;

	Eigen::Matrix2d cov;
	cov << sxx, sxy, sxy, syy;
	Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> solver(cov);
	// Eigen sorts eigenvalues ascending: column 1 is the major axis.
	const Eigen::Vector2d values = solver.eigenvalues();
	const Eigen::Vector2d major = solver.eigenvectors().col(1);

	out.cx = cx;
	out.cy = cy;
	out.alpha = scale * std::sqrt(std::max(0.0, values(1)));
	out.beta = scale * std::sqrt(std::max(0.0, values(0)));
	out.theta = (values(1) - values(0) < 1e-12)
			    ? 0.0
			    : normalise_angle(std::atan2(major(1), major(0)));
	clamp_axes(out, min_axis);
	return true;
}

bool ellipse_from_covariance(double cx, double cy, double sxx, double sxy, double syy, double scale,
			     Ellipse &out, double min_axis)
{
	const double lambda = std::sqrt((sxx - syy) * (sxx - syy) + 4.0 * sxy * sxy);
	const double l1 = (sxx + syy + lambda) / 2.0;
	const double l2 = (sxx + syy - lambda) / 2.0;
	if (l1 < 0.0)
		return false;
	out.cx = cx;
	out.cy = cy;
	out.alpha = scale * std::sqrt(l1);
	out.beta = scale * std::sqrt(std::max(0.0, l2));
	// The major eigenvector is (l1 - syy, sxy) (or (sxy, l1 - sxx)); the
	// thesis' atan(-sxy / (l1 - syy)) is this angle with y pointing up.
	if (lambda < 1e-12)
		out.theta = 0.0;
	else if (std::abs(l1 - syy) > std::abs(l1 - sxx))
		out.theta = normalise_angle(std::atan2(sxy, l1 - syy));
	else
		out.theta = normalise_angle(std::atan2(l1 - sxx, sxy));
	clamp_axes(out, min_axis);
	return true;
}

double ellipse_distance(const Ellipse &h, double x, double y)
{
	return std::sqrt(EllipseDistance(h).squared(x, y));
}

EllipseDistance::EllipseDistance(const Ellipse &h)
    : cx(h.cx), cy(h.cy), c(std::cos(h.theta)), s(std::sin(h.theta)), inv_a(1.0 / h.alpha),
      inv_b(1.0 / h.beta)
{
}

} // namespace handtrack
