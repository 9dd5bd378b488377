#include "handtrack/convex_hull.hpp"

#include <cstdint>

namespace handtrack
{

namespace
{

// Twice the signed area of the triangle o, a, b; 64 bits, as the coordinates may be large.
std::int64_t turn(const cv::Point &o, const cv::Point &a, const cv::Point &b)
{
	return std::int64_t(a.x - o.x) * (b.y - o.y) - std::int64_t(a.y - o.y) * (b.x - o.x);
}

bool row_order(const cv::Point &a, const cv::Point &b)
{
	return a.y < b.y || (a.y == b.y && a.x < b.x);
}

// OpenCV sorts by x, then y: the hull starts at the last point in that order.
bool column_order(const cv::Point &a, const cv::Point &b)
{
	return a.x < b.x || (a.x == b.x && a.y < b.y);
}

} // namespace

bool convex_hull_of_rows(std::span<const cv::Point> points, std::vector<cv::Point> &hull,
			 std::vector<int> &work)
{
	const int n = int(points.size());
	for (int i = 1; i < n; ++i)
		if (!row_order(points[i - 1], points[i]))
			return false;
	hull.clear();
	if (n == 0)
		return true;

	// Andrew's monotone chain, in the order the points come: down one side and back up the
	// other. A point on an edge is dropped (turn 0), as OpenCV drops it.
	work.resize(2 * size_t(n));
	int *chain = work.data();
	int k = 0;
	for (int i = 0; i < n; ++i) {
		while (k >= 2 && turn(points[chain[k - 2]], points[chain[k - 1]], points[i]) <= 0)
			--k;
		chain[k++] = i;
	}
	for (int i = n - 2, floor = k + 1; i >= 0; --i) {
		while (k >= floor &&
		       turn(points[chain[k - 2]], points[chain[k - 1]], points[i]) <= 0)
			--k;
		chain[k++] = i;
	}
	const int m = n == 1 ? 1 : k - 1; // the chain ends where it began
	if (m == 1) {
		hull.push_back(points[chain[0]]);
		return true;
	}
	if (m == 2) {
		// All on one line: OpenCV gives its two ends, the last in its order first.
		const cv::Point &a = points[chain[0]], &b = points[chain[1]];
		hull.push_back(column_order(a, b) ? b : a);
		hull.push_back(column_order(a, b) ? a : b);
		return true;
	}

	// OpenCV's direction: from its last point towards the one of greatest y, which makes
	// the shoelace sum over image coordinates positive.
	std::int64_t area = 0;
	int top = 0;
	for (int j = 0; j < m; ++j) {
		const cv::Point &p = points[chain[j]], &q = points[chain[j + 1 < m ? j + 1 : 0]];
		area += std::int64_t(p.x) * q.y - std::int64_t(q.x) * p.y;
		if (column_order(points[chain[top]], p))
			top = j;
	}
	const int step = area > 0 ? 1 : m - 1;
	auto at = [&](int start, int j) { return chain[(start + j * step) % m]; };

	// OpenCV then turns the cycle to begin at its least input index if the indices run up
	// all the way round from there, or at its greatest if they run down.
	int descents = 0, least = 0, most = 0;
	for (int j = 0; j < m; ++j) {
		const int here = at(top, j), next = at(top, j + 1);
		descents += here > next;
		if (here < at(top, least))
			least = j;
		if (here > at(top, most))
			most = j;
	}
	const int first = descents == 1 ? least : descents == m - 1 ? most : 0;
	for (int j = 0; j < m; ++j)
		hull.push_back(points[at(top, first + j)]);
	return true;
}

} // namespace handtrack
