#include "handtrack/mask_fill.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <vector>

namespace handtrack
{

namespace
{

using i64 = std::int64_t;
constexpr int kShift = 16; // OpenCV's sub-pixel bits for drawing
constexpr i64 kOne = i64(1) << kShift;

struct Point64 {
	i64 x, y;
};

void set_pixel(cv::Mat &m, i64 x, i64 y)
{
	if (x >= 0 && y >= 0 && x < m.cols && y < m.rows)
		m.ptr<uchar>(int(y))[x] = 255;
}

// Cohen-Sutherland clipping of a segment to [0, width - 1] x [0, height - 1] in integer
// arithmetic, truncating divisions: where a line leaves the image decides its pixels.
bool clip_segment(i64 width, i64 height, Point64 &a, Point64 &b)
{
	if (width <= 0 || height <= 0)
		return false;
	const i64 right = width - 1, bottom = height - 1;
	const auto outcode = [&](const Point64 &p) {
		return int(p.x < 0) | int(p.x > right) << 1 | int(p.y < 0) << 2 |
		       int(p.y > bottom) << 3;
	};
	int ca = outcode(a), cb = outcode(b);
	if ((ca & cb) != 0 || (ca | cb) == 0)
		return (ca | cb) == 0;
	// First onto the top or bottom edge, then onto the left or right one.
	if (ca & 12) {
		const i64 edge = ca < 8 ? 0 : bottom;
		a.x += (edge - a.y) * (b.x - a.x) / (b.y - a.y);
		a.y = edge;
		ca = int(a.x < 0) | int(a.x > right) << 1;
	}
	if (cb & 12) {
		const i64 edge = cb < 8 ? 0 : bottom;
		b.x += (edge - b.y) * (b.x - a.x) / (b.y - a.y);
		b.y = edge;
		cb = int(b.x < 0) | int(b.x > right) << 1;
	}
	if ((ca & cb) == 0 && (ca | cb) != 0) {
		if (ca) {
			const i64 edge = ca == 1 ? 0 : right;
			a.y += (edge - a.x) * (b.y - a.y) / (b.x - a.x);
			a.x = edge;
			ca = 0;
		}
		if (cb) {
			const i64 edge = cb == 1 ? 0 : right;
			b.y += (edge - b.x) * (b.y - a.y) / (b.x - a.x);
			b.x = edge;
			cb = 0;
		}
	}
	return (ca | cb) == 0;
}

// An 8-connected Bresenham line between integer points, walked left to right, the error
// term starting at major - 2 minor.
void line_integer(cv::Mat &m, Point64 a, Point64 b)
{
	const bool outside = a.x < 0 || b.x < 0 || a.y < 0 || b.y < 0 || a.x >= m.cols ||
			     b.x >= m.cols || a.y >= m.rows || b.y >= m.rows;
	if (outside && !clip_segment(m.cols, m.rows, a, b))
		return;
	if (b.x < a.x)
		std::swap(a, b);
	const i64 dx = b.x - a.x, dy = std::abs(b.y - a.y);
	const int sy = b.y < a.y ? -1 : 1;
	const bool y_major = dy > dx;
	const i64 major = y_major ? dy : dx, minor = y_major ? dx : dy;
	i64 err = major - 2 * minor, x = a.x, y = a.y;
	for (i64 i = 0; i <= major; ++i) {
		set_pixel(m, x, y);
		const bool diagonal = err < 0;
		err += diagonal ? 2 * major - 2 * minor : -2 * minor;
		if (y_major) {
			y += sy;
			x += diagonal;
		} else {
			x += 1;
			y += diagonal ? sy : 0;
		}
	}
}

// A line between 16.16 fixed-point points: one pixel per step along the major axis, the
// minor coordinate advanced by the truncated slope from the rounded start.
void line_fixed(cv::Mat &m, Point64 a, Point64 b)
{
	if (!clip_segment(i64(m.cols) << kShift, i64(m.rows) << kShift, a, b))
		return;
	const i64 ax = std::abs(b.x - a.x), ay = std::abs(b.y - a.y);
	const bool x_major = ax > ay;
	if (x_major ? b.x < a.x : b.y < a.y)
		std::swap(a, b);
	const i64 step =
		x_major ? ((b.y - a.y) << kShift) / (ax | 1) : ((b.x - a.x) << kShift) / (ay | 1);
	int count = int(x_major ? (b.x - a.x) >> kShift : (b.y - a.y) >> kShift);
	set_pixel(m, (b.x + (kOne >> 1)) >> kShift, (b.y + (kOne >> 1)) >> kShift);
	a.x += kOne >> 1;
	a.y += kOne >> 1;
	if (x_major)
		for (i64 x = a.x >> kShift, y = a.y; count >= 0; --count, ++x, y += step)
			set_pixel(m, x, y >> kShift);
	else
		for (i64 x = a.x, y = a.y >> kShift; count >= 0; --count, x += step, ++y)
			set_pixel(m, x >> kShift, y);
}

// The outline first (integer lines at shift 0, fixed-point ones at 16), then the rows
// between the two edge chains that start at the top vertex, each edge's x stepped by its
// rounded slope; rows span round-half-up of both edges.
template <class Vertex> void fill_convex(cv::Mat &img, const Vertex *v, int n, int shift)
{
	const i64 delta = i64(1) << shift >> 1;
	Point64 prev{i64(v[n - 1].x) << (kShift - shift), i64(v[n - 1].y) << (kShift - shift)};
	i64 xmin = v[0].x, xmax = v[0].x, ymin = v[0].y, ymax = v[0].y;
	int top = 0;
	for (int i = 0; i < n; ++i) {
		if (v[i].y < ymin) {
			ymin = v[i].y;
			top = i;
		}
		ymax = std::max<i64>(ymax, v[i].y);
		xmax = std::max<i64>(xmax, v[i].x);
		xmin = std::min<i64>(xmin, v[i].x);
		const Point64 p{i64(v[i].x) << (kShift - shift), i64(v[i].y) << (kShift - shift)};
		if (shift == 0)
			line_integer(img, {prev.x >> kShift, prev.y >> kShift},
				     {p.x >> kShift, p.y >> kShift});
		else
			line_fixed(img, prev, p);
		prev = p;
	}
	xmin = (xmin + delta) >> shift;
	xmax = (xmax + delta) >> shift;
	ymin = (ymin + delta) >> shift;
	ymax = (ymax + delta) >> shift;
	if (n < 3 || xmax < 0 || ymax < 0 || xmin >= img.cols || ymin >= img.rows)
		return;
	ymax = std::min<i64>(ymax, img.rows - 1);
	struct Edge {
		int idx, di;
		i64 x, dx;
		int ye;
	};
	std::array<Edge, 2> edge{Edge{top, 1, -kOne, 0, int(ymin)},
				 Edge{top, n - 1, -kOne, 0, int(ymin)}};
	int edges = n;
	int y = int(ymin);
	do {
		for (Edge &e : edge) {
			if (y < e.ye)
				continue;
			int from = e.idx, to = e.idx + e.di;
			if (to >= n)
				to -= n;
			while (edges-- > 0) {
				const int ty = int((i64(v[to].y) + delta) >> shift);
				if (ty > y) {
					const i64 xs = i64(v[from].x) << (kShift - shift);
					const i64 xe = i64(v[to].x) << (kShift - shift);
					e.ye = ty;
					e.dx = ((xe - xs) * 2 + (i64(ty) - y)) /
					       (2 * (i64(ty) - y));
					e.x = xs;
					e.idx = to;
					break;
				}
				from = to;
				to += e.di;
				if (to >= n)
					to -= n;
			}
		}
		if (edges < 0)
			break;
		if (y >= 0) {
			const bool swapped = edge[0].x > edge[1].x;
			int x1 = int((edge[swapped].x + (kOne >> 1)) >> kShift);
			int x2 = int((edge[!swapped].x + (kOne >> 1)) >> kShift);
			if (x2 >= 0 && x1 < img.cols) {
				x1 = std::max(x1, 0);
				x2 = std::min(x2, img.cols - 1);
				std::memset(img.ptr<uchar>(y) + x1, 255, size_t(x2 - x1 + 1));
			}
		}
		edge[0].x += edge[0].dx;
		edge[1].x += edge[1].dx;
	} while (++y <= int(ymax));
}

// OpenCV's sine table at whole degrees, 0..450 (cosine at 450 - a), read once through its
// public ellipse2Poly: a unit circle at 1-degree steps gives (table[450 - a], table[a]).
const std::array<float, 451> &sine_table()
{
	static const std::array<float, 451> table = [] {
		std::array<float, 451> t{};
		std::vector<cv::Point2d> unit;
		cv::ellipse2Poly(cv::Point2d(0, 0), cv::Size2d(1, 1), 0, 0, 360, 1, unit);
		for (int a = 0; a <= 360; ++a) {
			t[size_t(a)] = float(unit[size_t(a)].y);
			t[size_t(450 - a)] = float(unit[size_t(a)].x);
		}
		return t;
	}();
	return table;
}

} // namespace

void fill_mask(cv::Mat &mask, std::uint8_t value)
{
	CV_Assert(mask.type() == CV_8U);
	for (int y = 0; y < mask.rows; ++y)
		std::memset(mask.ptr<uchar>(y), value, size_t(mask.cols));
}

void clear_where(cv::Mat &mask, const cv::Mat &where)
{
	CV_Assert(mask.type() == CV_8U && where.type() == CV_8U && mask.size() == where.size());
	// The bounds in locals: a byte store may alias the Mat's own fields, which would keep
	// the compiler from vectorising.
	const int rows = mask.rows, cols = mask.cols;
	for (int y = 0; y < rows; ++y) {
		uchar *m = mask.ptr<uchar>(y);
		const uchar *w = where.ptr<uchar>(y);
		for (int x = 0; x < cols; ++x)
			m[x] = w[x] ? 0 : m[x];
	}
}

void fill_convex_polygon(cv::Mat &mask, std::span<const cv::Point> points)
{
	CV_Assert(mask.type() == CV_8U);
	if (!points.empty())
		fill_convex(mask, points.data(), int(points.size()), 0);
}

void fill_ellipse(cv::Mat &mask, cv::Point centre, cv::Size axes, double angle_degrees)
{
	CV_Assert(mask.type() == CV_8U && axes.width >= 0 && axes.height >= 0);
	const std::array<float, 451> &table = sine_table();
	int angle = cvRound(angle_degrees);
	while (angle < 0)
		angle += 360;
	while (angle > 360)
		angle -= 360;
	const Point64 c{i64(centre.x) << kShift, i64(centre.y) << kShift};
	const i64 a = i64(axes.width) << kShift, b = i64(axes.height) << kShift;
	// Corners every 90, 30, 18 or 5 degrees as the ellipse grows past 3, 10 and 15 pixels.
	const int size = int((std::max(a, b) + (kOne >> 1)) >> kShift);
	const int step = size < 3 ? 90 : size < 10 ? 30 : size < 15 ? 18 : 5;
	const float cosv = table[size_t(450 - angle)], sinv = table[size_t(angle)];
	std::array<Point64, 360 / 5 + 2> v;
	int n = 0;
	for (int t = 0; t < 360 + step; t += step) {
		const int d = std::min(t, 360);
		const double x = double(a) * table[size_t(450 - d)],
			     y = double(b) * table[size_t(d)];
		const double px = double(c.x) + x * cosv - y * sinv;
		const double py = double(c.y) + x * sinv + y * cosv;
		// Whole pixels rounded, then the sub-pixel rest rounded on top.
		Point64 p{i64(cvRound(px / double(kOne))) << kShift, i64(cvRound(py / double(kOne)))
									     << kShift};
		p.x += cvRound(px - double(p.x));
		p.y += cvRound(py - double(p.y));
		if (n == 0 || p.x != v[size_t(n - 1)].x || p.y != v[size_t(n - 1)].y)
			v[size_t(n++)] = p;
	}
	if (n == 1) {
		v[0] = v[1] = c;
		n = 2;
	}
	fill_convex(mask, v.data(), n, kShift);
}

} // namespace handtrack
