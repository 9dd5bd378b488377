#include "handtrack/component_labeller.hpp"

#include <algorithm>
#include <climits>
#include <cstddef>
#include <stdexcept>

// Run-length labelling. Each row's runs are found (the SIMD part), each run is
// united with the runs of the row above that it touches under 8-connectivity,
// and every union keeps the smaller run index as the root. Runs are numbered
// in raster order, so a component's root is its first run and the root's
// first pixel is the component's first pixel in raster order: numbering the
// roots in run order is the contract's numbering, with no sort.

namespace handtrack
{

// The SIMD run finders (src/simd/runs_*.cpp, one generic source compiled per
// ISA). Raw row pointers for the same reason as the LBP kernels: the
// ISA-compiled files must call no inline function of OpenCV's core.
namespace simd
{
#if defined(HANDTRACK_RUNS_SSE2)
int row_runs_sse2(const std::uint8_t *row, int cols, int *starts, int *ends);
#endif
#if defined(HANDTRACK_RUNS_AVX2)
int row_runs_avx2(const std::uint8_t *row, int cols, int *starts, int *ends);
#endif
#if defined(HANDTRACK_RUNS_NEON)
int row_runs_neon(const std::uint8_t *row, int cols, int *starts, int *ends);
#endif
} // namespace simd

namespace
{

// ComponentLabeller::RowRuns.
using RowRuns = int (*)(const std::uint8_t *row, int cols, int *starts, int *ends);

int scalar_row_runs(const std::uint8_t *row, int cols, int *starts, int *ends)
{
	int count = 0;
	int x = 0;
	while (x < cols) {
		while (x < cols && row[x] == 0)
			++x;
		if (x == cols)
			break;
		starts[count] = x;
		while (x < cols && row[x] != 0)
			++x;
		ends[count++] = x;
	}
	return count;
}

RowRuns row_runs_for(Isa isa)
{
	if (!isa_available(isa))
		throw std::invalid_argument("component labeller: instruction set '" +
					    std::string(to_string(isa)) +
					    "' is not available on this build or CPU");
	switch (isa) {
	case Isa::Scalar:
		return scalar_row_runs;
#if defined(HANDTRACK_RUNS_SSE2)
	case Isa::Sse2:
		return simd::row_runs_sse2;
#endif
#if defined(HANDTRACK_RUNS_AVX2)
	case Isa::Avx2:
		return simd::row_runs_avx2;
#endif
#if defined(HANDTRACK_RUNS_NEON)
	case Isa::Neon:
		return simd::row_runs_neon;
#endif
	default:
		throw std::logic_error("component labeller: no run finder for " +
				       std::string(to_string(isa)));
	}
}

// 0^2 + 1^2 + ... + k^2, 0 for k = -1.
std::int64_t sum_of_squares(std::int64_t k)
{
	return k * (k + 1) * (2 * k + 1) / 6;
}

// 0 + 1 + ... + k.
std::int64_t sum_to(std::int64_t k)
{
	return k * (k + 1) / 2;
}

std::string size_text(cv::Size s)
{
	return std::to_string(s.width) + "x" + std::to_string(s.height);
}

PixelMoments to_moments(std::int64_t n, std::int64_t sx, std::int64_t sy, std::int64_t sxx,
			std::int64_t sxy, std::int64_t syy)
{
	PixelMoments m;
	m.n = static_cast<double>(n);
	m.sx = static_cast<double>(sx);
	m.sy = static_cast<double>(sy);
	m.sxx = static_cast<double>(sxx);
	m.sxy = static_cast<double>(sxy);
	m.syy = static_cast<double>(syy);
	return m;
}

} // namespace

ComponentLabeller::ComponentLabeller(cv::Size max_size) : max_size_(max_size)
{
	if (max_size.width < 0 || max_size.height < 0)
		throw std::invalid_argument("component labeller: max_size " + size_text(max_size) +
					    " has a negative side");
	// The largest sums come from an all-foreground image. Below 2^53 every
	// partial sum of PixelMoments::add is an exact double, which is what makes
	// the integer sums equal to it bit for bit; long double keeps this check
	// itself from overflowing.
	const long double w = max_size.width, h = max_size.height;
	const long double limit = 9007199254740992.0L; // 2^53
	const long double sxx = h * (w - 1) * w * (2 * w - 1) / 6;
	const long double syy = w * (h - 1) * h * (2 * h - 1) / 6;
	const long double sxy = (w - 1) * w / 2 * (h - 1) * h / 2;
	if (w * h > INT_MAX || sxx >= limit || syy >= limit || sxy >= limit)
		throw std::invalid_argument("component labeller: max_size " + size_text(max_size) +
					    " is too large for exact moments");

	// A row of c pixels holds at most (c + 1) / 2 runs (one pixel, one gap),
	// and 8-connected components are at most one per 2x2 cell.
	const std::size_t half_cols = static_cast<std::size_t>(max_size.width + 1) / 2;
	const std::size_t half_rows = static_cast<std::size_t>(max_size.height + 1) / 2;
	const std::size_t max_runs = static_cast<std::size_t>(max_size.height) * half_cols;
	max_components_ = half_cols * half_rows;
	row_first_.resize(static_cast<std::size_t>(max_size.height) + 1);
	starts_ = std::make_unique_for_overwrite<int[]>(max_runs);
	ends_ = std::make_unique_for_overwrite<int[]>(max_runs);
	parent_ = std::make_unique_for_overwrite<int[]>(max_runs);
	run_component_ = std::make_unique_for_overwrite<int[]>(max_runs);
	sums_ = std::make_unique_for_overwrite<Sums[]>(max_components_);
	final_label_ = std::make_unique_for_overwrite<int[]>(max_components_);
	survivors_.reserve(max_components_);
}

void ComponentLabeller::find_runs(const cv::Mat &mask, RowRuns row_runs)
{
	int total = 0;
	for (int y = 0; y < mask.rows; ++y) {
		row_first_[y] = total;
		total += row_runs(mask.ptr<std::uint8_t>(y), mask.cols, starts_.get() + total,
				  ends_.get() + total);
	}
	row_first_[mask.rows] = total;
	for (int r = 0; r < total; ++r)
		parent_[r] = r;
}

void ComponentLabeller::union_rows(int rows)
{
	int *const parent = parent_.get();
	const auto root = [parent](int r) {
		// Path halving: parents only ever move to smaller indices, so this
		// keeps parent[r] <= r.
		while (parent[r] != r) {
			parent[r] = parent[parent[r]];
			r = parent[r];
		}
		return r;
	};
	for (int y = 1; y < rows; ++y) {
		const int above_end = row_first_[y];
		const int end = row_first_[y + 1];
		int above = row_first_[y - 1];
		for (int r = row_first_[y]; r < end; ++r) {
			const int a = starts_[r], b = ends_[r];
			// Runs above that end left of a - 1 touch neither this run
			// nor any later one.
			while (above < above_end && ends_[above] < a)
				++above;
			int k = above;
			for (; k < above_end && starts_[k] <= b; ++k) {
				const int ra = root(r), rk = root(k);
				if (ra < rk)
					parent[rk] = ra;
				else if (rk < ra)
					parent[ra] = rk;
			}
			// The last run above that touched this one may also touch
			// the next.
			if (k > above)
				above = k - 1;
		}
	}
}

int ComponentLabeller::resolve(int rows)
{
	int components = 0;
	for (int y = 0; y < rows; ++y) {
		const std::int64_t yy = y;
		for (int r = row_first_[y]; r < row_first_[y + 1]; ++r) {
			int component;
			const int p = parent_[r];
			if (p == r) {
				component = components++;
				sums_[component] =
					Sums{0, 0, 0, 0, 0, 0, INT_MAX, -1, y, y, INT64_MAX};
			} else {
				// p < r was resolved already, so parent_[p] is the root.
				const int top = parent_[p];
				parent_[r] = top;
				component = run_component_[top];
			}
			run_component_[r] = component;

			const std::int64_t a = starts_[r], b = ends_[r];
			const std::int64_t n = b - a;
			const std::int64_t sx = sum_to(b - 1) - sum_to(a - 1);
			Sums &s = sums_[component];
			s.n += n;
			s.sx += sx;
			s.sy += n * yy;
			s.sxx += sum_of_squares(b - 1) - sum_of_squares(a - 1);
			s.sxy += sx * yy;
			s.syy += n * yy * yy;
			s.first_block = std::min(s.first_block,
						 (yy >> 1) * max_size_.width + (starts_[r] >> 1));
			s.x0 = std::min(s.x0, starts_[r]);
			s.x1 = std::max(s.x1, ends_[r] - 1);
			// Rows are visited in order, so the last row seen is the
			// lowest.
			s.y1 = y;
		}
	}
	return components;
}

void ComponentLabeller::write_labels(cv::Mat &labels)
{
	const int cols = labels.cols;
	for (int y = 0; y < labels.rows; ++y) {
		int *l = labels.ptr<int>(y);
		int x = 0;
		for (int r = row_first_[y]; r < row_first_[y + 1]; ++r) {
			std::fill(l + x, l + starts_[r], 0);
			std::fill(l + starts_[r], l + ends_[r], final_label_[run_component_[r]]);
			x = ends_[r];
		}
		std::fill(l + x, l + cols, 0);
	}
}

bool ComponentLabeller::label(const cv::Mat &mask, int min_area, cv::Mat &labels,
			      std::vector<Component> &out, Isa isa, std::string *error,
			      ComponentOrder order)
{
	if (mask.type() != CV_8UC1) {
		if (error)
			*error = "component labeller: mask must be CV_8UC1, got type " +
				 std::to_string(mask.type());
		return false;
	}
	if (mask.cols > max_size_.width || mask.rows > max_size_.height) {
		if (error)
			*error = "component labeller: mask is " + size_text(mask.size()) +
				 ", larger than the labeller's max_size " + size_text(max_size_);
		return false;
	}
	// Before touching any output, so that a bad ISA changes nothing.
	const RowRuns row_runs = row_runs_for(isa);

	labels.create(mask.size(), CV_32S);
	out.clear();
	if (out.capacity() < max_components_)
		out.reserve(max_components_);
	if (mask.empty())
		return true;

	find_runs(mask, row_runs);
	union_rows(mask.rows);
	const int components = resolve(mask.rows);
	survivors_.clear();
	for (int c = 0; c < components; ++c) {
		final_label_[c] = 0;
		if (sums_[c].n >= min_area)
			survivors_.push_back(c);
	}
	// Components are created in order of their first run, which is raster
	// order of first pixels; only the block order needs a sort.
	if (order == ComponentOrder::FirstBlock)
		std::sort(survivors_.begin(), survivors_.end(), [this](int a, int b) {
			return sums_[a].first_block < sums_[b].first_block;
		});
	for (const int c : survivors_) {
		const Sums &s = sums_[c];
		final_label_[c] = int(out.size()) + 1;
		Component k;
		k.area = static_cast<int>(s.n);
		k.box = cv::Rect(s.x0, s.y0, s.x1 - s.x0 + 1, s.y1 - s.y0 + 1);
		k.moments = to_moments(s.n, s.sx, s.sy, s.sxx, s.sxy, s.syy);
		out.push_back(k);
	}
	write_labels(labels);
	return true;
}

int find_row_runs(const std::uint8_t *row, int cols, int *starts, int *ends, Isa isa)
{
	return row_runs_for(isa)(row, cols, starts, ends);
}

void label_components_reference(const cv::Mat &mask, int min_area, cv::Mat &labels,
				std::vector<Component> &out)
{
	CV_Assert(mask.type() == CV_8UC1);
	labels.create(mask.size(), CV_32S);
	labels.setTo(0);
	out.clear();

	// Provisional labels 1..n for every component, in the order the raster
	// scan meets their first pixel; filtered and renumbered afterwards.
	std::vector<Component> found;
	std::vector<cv::Point> queue;
	for (int y = 0; y < mask.rows; ++y) {
		for (int x = 0; x < mask.cols; ++x) {
			if (mask.at<std::uint8_t>(y, x) == 0 || labels.at<int>(y, x) != 0)
				continue;
			const int id = static_cast<int>(found.size()) + 1;
			Component c;
			int x0 = x, x1 = x, y0 = y, y1 = y;
			queue.assign(1, cv::Point(x, y));
			labels.at<int>(y, x) = id;
			for (std::size_t head = 0; head < queue.size(); ++head) {
				const cv::Point p = queue[head];
				++c.area;
				c.moments.add(p.x, p.y);
				x0 = std::min(x0, p.x);
				x1 = std::max(x1, p.x);
				y0 = std::min(y0, p.y);
				y1 = std::max(y1, p.y);
				for (int dy = -1; dy <= 1; ++dy) {
					for (int dx = -1; dx <= 1; ++dx) {
						const int nx = p.x + dx, ny = p.y + dy;
						if (nx < 0 || ny < 0 || nx >= mask.cols ||
						    ny >= mask.rows)
							continue;
						if (mask.at<std::uint8_t>(ny, nx) == 0 ||
						    labels.at<int>(ny, nx) != 0)
							continue;
						labels.at<int>(ny, nx) = id;
						queue.emplace_back(nx, ny);
					}
				}
			}
			c.box = cv::Rect(x0, y0, x1 - x0 + 1, y1 - y0 + 1);
			found.push_back(c);
		}
	}

	std::vector<int> renumbered(found.size() + 1, 0);
	for (std::size_t i = 0; i < found.size(); ++i) {
		if (found[i].area < min_area)
			continue;
		out.push_back(found[i]);
		renumbered[i + 1] = static_cast<int>(out.size());
	}
	for (int y = 0; y < labels.rows; ++y)
		for (int x = 0; x < labels.cols; ++x)
			labels.at<int>(y, x) = renumbered[labels.at<int>(y, x)];
}

} // namespace handtrack
