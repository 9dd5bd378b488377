#include "handtrack/haar_cascade.hpp"

#include "handtrack/lbp.hpp" // Isa

#include "simd/avx2_clones.hpp"

#include <opencv2/core/persistence.hpp>

#include <algorithm>
#include <atomic>
#include <cfloat>
#include <cmath>
#include <cstring>

// The float and double expressions below are OpenCV's, one rounding per operation:
// CMakeLists.txt compiles this file with -ffp-contract=off so that no multiply-add fuses.

namespace handtrack
{

namespace simd
{
// The vector kernels of this build: src/simd/haar_avx2.cpp on x86-64, src/simd/haar_neon.cpp
// on AArch64 (the same contracts).
#if defined(HANDTRACK_HAAR_AVX2)
#define HANDTRACK_HAAR_VECTOR(name) name##_avx2
#elif defined(HANDTRACK_HAAR_NEON)
#define HANDTRACK_HAAR_VECTOR(name) name##_neon
#endif
#if defined(HANDTRACK_HAAR_VECTOR)
// HaarCascade::stage_over and stage_row for the windows [0, returned) of n, a multiple of 8.
// shared (shared_count of them): the stage's distinct corners' offsets, which its nodes' c
// index, for the scattered windows; null: the nodes' o.
std::size_t HANDTRACK_HAAR_VECTOR(haar_stage)(const std::int32_t *sum, const int *offset, int step,
					      const float *norm, std::uint8_t *pass, std::size_t n,
					      const HaarCascade::Node *node, int count,
					      float threshold, const int *shared, int shared_count);
std::size_t HANDTRACK_HAAR_VECTOR(haar_stage_row)(const std::int32_t *row, int step,
						  const float *norm, std::uint8_t *pass,
						  std::size_t n, const HaarCascade::Node *node,
						  int count, float threshold);
// A row of the integral images (integral_row below), the same sums.
void HANDTRACK_HAAR_VECTOR(haar_integral_row)(const std::uint8_t *p, int w,
					      const std::int32_t *sum_above,
					      const std::uint32_t *sq_above, std::int32_t *sum_row,
					      std::uint32_t *sq_row);
// resize_row's inside pixels from x to end (the source row sw wide): returns where it
// stopped, the same 8.8 values; the scalar loop finishes the row.
int HANDTRACK_HAAR_VECTOR(haar_resize_row)(const std::uint8_t *s, int sw, int x, int end,
					   const int *xo, const int *xc, std::uint16_t *r);
// HaarCascade::gate_row for the windows [0, returned) of n, a multiple of 8.
std::size_t HANDTRACK_HAAR_VECTOR(haar_gate_row)(const std::int32_t *sum_row,
						 const std::uint32_t *sq_row, int step,
						 const int *inner, double inner_area, std::size_t n,
						 float *norm, std::uint8_t *gate);
#endif
} // namespace simd

namespace
{

// The threshold OpenCV 4.6 subtracts from each stage's (as float) when it loads a cascade.
constexpr float stage_eps = 1e-5f;
// OpenCV 4.6 groups with eps 0.2 (detectMultiScale's GROUP_EPS).
constexpr double group_eps = 0.2;

bool fail(std::string *error, const std::string &what)
{
	if (error)
		*error = what;
	return false;
}

// The integral image's four corners of r, in rows of stride (top-left, top-right,
// bottom-left, bottom-right).
void corners(const cv::Rect &r, int stride, int o[4])
{
	o[0] = r.y * stride + r.x;
	o[1] = r.y * stride + r.x + r.width;
	o[2] = (r.y + r.height) * stride + r.x;
	o[3] = (r.y + r.height) * stride + r.x + r.width;
}

template <class T> inline T rect_sum(const T *p, const int o[4])
{
	return T(p[o[0]] - p[o[1]] - p[o[2]] + p[o[3]]);
}

// One horizontal pass of the exact bilinear resize: 8.8 fixed point, as OpenCV's
// ufixedpoint16 rows; left of min_x the first pixel, from max_x the last offset's.
void resize_row(const std::uint8_t *s, int sw, int dw, int min_x, int max_x, const int *xo,
		const int *xc, std::uint16_t *r, bool vector)
{
	int x = 0;
	const std::uint16_t first = std::uint16_t(s[0] << 8);
	for (; x < min_x; ++x)
		r[x] = first;
#if defined(HANDTRACK_HAAR_VECTOR)
	if (vector)
		x = simd::HANDTRACK_HAAR_VECTOR(haar_resize_row)(s, sw, x, max_x, xo, xc, r);
#else
	(void)sw;
	(void)vector;
#endif
	for (; x < max_x; ++x) {
		const int c1 = xc[x];
		const std::uint8_t *p = s + xo[x];
		r[x] = std::uint16_t((256 - c1) * p[0] + c1 * p[1]);
	}
	if (x < dw) {
		const std::uint16_t last = std::uint16_t(s[xo[dw - 1]] << 8);
		for (; x < dw; ++x)
			r[x] = last;
	}
}

// The vertical pass of the exact bilinear resize: the two 8.8 rows weighted in 1/256 and
// rounded to bytes. Built for AVX2 too (src/simd/avx2_clones.hpp), 16 pixels a step where
// SSE2's build takes 8 (and emulates the 32-bit multiply).
HANDTRACK_AVX2_CLONES void blend_rows(const std::uint16_t *r0, const std::uint16_t *r1,
				      std::uint32_t c0, std::uint32_t c1, std::uint8_t *d, int n)
{
	for (int x = 0; x < n; ++x)
		d[x] = std::uint8_t((r0[x] * c0 + r1[x] * c1 + 32768u) >> 16);
}

// Where output position val samples the source (OpenCV's interpolationLinear with
// softdouble, which is IEEE double arithmetic): offset and weight of the second pixel
// in 1/256, or a border side.
enum class Side { left, inside, right };
Side linear_coeff(double scale, int val, int srcsize, int &offset, int &c1)
{
	const double f = scale * (double(val) + 0.5) - 0.5;
	const int i = int(std::floor(f));
	if (i < 0 || srcsize <= 1)
		return Side::left;
	if (i >= srcsize - 1) {
		offset = srcsize - 1;
		return Side::right;
	}
	offset = i;
	c1 = int(std::lrint((f - double(i)) * 256.0));
	return Side::inside;
}

// The 2x2 block means INTER_AREA gives at exactly half size, which cv::resize uses for
// INTER_LINEAR_EXACT at that scale.
void half_area(const cv::Mat &src, cv::Size size, std::uint8_t *dst)
{
	for (int y = 0; y < size.height; ++y) {
		const std::uint8_t *a = src.ptr<std::uint8_t>(2 * y),
				   *b = src.ptr<std::uint8_t>(2 * y + 1);
		std::uint8_t *d = dst + std::size_t(y) * size.width;
		for (int x = 0; x < size.width; ++x)
			d[x] = std::uint8_t(
				(a[2 * x] + a[2 * x + 1] + b[2 * x] + b[2 * x + 1] + 2) >> 2);
	}
}

} // namespace

void linear_exact_resize(const cv::Mat &src, cv::Size size, std::uint8_t *dst, std::uint16_t *rows,
			 int *x_offset, int *x_coeff, bool vector)
{
	// The kernel is AVX2 on x86-64: asked for on a CPU without it, the scalar pass runs.
	vector = vector && HaarCascade::simd_available();
	const int sw = src.cols, sh = src.rows, dw = size.width, dh = size.height;
	if (size == src.size()) {
		for (int y = 0; y < sh; ++y)
			std::memcpy(dst + std::size_t(y) * dw, src.ptr(y), std::size_t(dw));
		return;
	}
	const double inv_x = double(dw) / sw, inv_y = double(dh) / sh;
	const double scale_x = 1.0 / inv_x, scale_y = 1.0 / inv_y;
	const int iscale_x = cvRound(scale_x), iscale_y = cvRound(scale_y);
	if (std::abs(scale_x - iscale_x) < DBL_EPSILON &&
	    std::abs(scale_y - iscale_y) < DBL_EPSILON && iscale_x == 2 && iscale_y == 2) {
		half_area(src, size, dst);
		return;
	}
	int min_x = 0, max_x = dw;
	for (int x = 0; x < dw; ++x) {
		switch (linear_coeff(scale_x, x, sw, x_offset[x], x_coeff[x])) {
		case Side::left:
			min_x = std::max(min_x, x + 1);
			break;
		case Side::right:
			max_x = std::min(max_x, x);
			break;
		case Side::inside:
			break;
		}
	}
	// Two resized rows, tagged with their source row.
	std::uint16_t *row[2] = {rows, rows + dw};
	int tag[2] = {-1, -1};
	auto resized = [&](int sy) -> const std::uint16_t * {
		for (int k = 0; k < 2; ++k)
			if (tag[k] == sy)
				return row[k];
		// Replace the one that is not the other needed row (the lower index is older).
		const int k = tag[0] < tag[1] ? 0 : 1;
		tag[k] = sy;
		resize_row(src.ptr<std::uint8_t>(sy), sw, dw, min_x, max_x, x_offset, x_coeff,
			   row[k], vector);
		return row[k];
	};
	for (int y = 0; y < dh; ++y) {
		std::uint8_t *d = dst + std::size_t(y) * dw;
		int oy = 0, c1 = 0;
		const Side side = linear_coeff(scale_y, y, sh, oy, c1);
		if (side != Side::inside) {
			const std::uint16_t *r = resized(side == Side::left ? 0 : sh - 1);
			for (int x = 0; x < dw; ++x)
				d[x] = std::uint8_t((r[x] + 128) >> 8);
			continue;
		}
		const std::uint16_t *r0 = resized(oy);
		const std::uint16_t *r1 = resized(oy + 1);
		blend_rows(r0, r1, std::uint32_t(256 - c1), std::uint32_t(c1), d, dw);
	}
}

bool HaarCascade::load(const std::string &path, std::string *error)
{
	stages_.clear();
	stumps_.clear();
	features_.clear();
	nodes_.clear();
	stage_corners_.clear();
	corner_offsets_.clear();
	stride_ = 0;
	cv::FileStorage fs;
	try {
		if (!fs.open(path, cv::FileStorage::READ))
			return fail(error, "cannot open cascade '" + path + "'");
	} catch (const cv::Exception &e) {
		return fail(error, "cannot read cascade '" + path + "': " + e.what());
	}
	const cv::FileNode root = fs.getFirstTopLevelNode();
	if ((std::string)root["stageType"] != "BOOST" || (std::string)root["featureType"] != "HAAR")
		return fail(error, "'" + path + "' is not a BOOST cascade of HAAR features");
	window_ = cv::Size((int)root["width"], (int)root["height"]);
	if (window_.width <= 2 || window_.height <= 2)
		return fail(error, "'" + path + "': bad window size");
	if ((int)root["featureParams"]["maxCatCount"] != 0)
		return fail(error, "'" + path + "': categorical features are not supported");
	const cv::FileNode stages = root["stages"];
	if (stages.empty())
		return fail(error, "'" + path + "': no stages");
	for (const cv::FileNode &s : stages) {
		Stage stage;
		stage.threshold = (float)s["stageThreshold"] - stage_eps;
		const cv::FileNode weak = s["weakClassifiers"];
		if (weak.empty())
			return fail(error, "'" + path + "': a stage without classifiers");
		stage.first = int(stumps_.size());
		stage.count = int(weak.size());
		for (const cv::FileNode &w : weak) {
			const cv::FileNode nodes = w["internalNodes"], leaves = w["leafValues"];
			if (nodes.size() != 4 || leaves.size() != 2)
				return fail(error, "'" + path + "': only stumps are supported");
			Stump st;
			st.feature = (int)nodes[2];
			st.threshold = (float)nodes[3];
			st.left = (float)leaves[0];
			st.right = (float)leaves[1];
			stumps_.push_back(st);
		}
		stages_.push_back(stage);
	}
	const cv::FileNode features = root["features"];
	for (const cv::FileNode &f : features) {
		if ((int)f["tilted"] != 0) {
			stages_.clear();
			return fail(error, "'" + path + "': tilted features are not supported");
		}
		Feature feature{};
		int k = 0;
		for (const cv::FileNode &r : f["rects"]) {
			if (k == 3 || r.size() != 5) {
				stages_.clear();
				return fail(error,
					    "'" + path + "': a feature of more than 3 rects");
			}
			feature.rect[k] = cv::Rect((int)r[0], (int)r[1], (int)r[2], (int)r[3]);
			feature.weight[k] = (float)r[4];
			++k;
		}
		features_.push_back(feature);
	}
	for (const Stump &st : stumps_)
		if (st.feature < 0 || st.feature >= int(features_.size())) {
			stages_.clear();
			return fail(error, "'" + path + "': a feature index out of range");
		}
	norm_area_ = double((window_.width - 2) * (window_.height - 2));
	list_stage_corners();
	return true;
}

void HaarCascade::list_stage_corners()
{
	nodes_.resize(stumps_.size());
	for (Stage &stage : stages_) {
		stage.corner_first = int(stage_corners_.size());
		int named = 0;
		for (int i = stage.first; i < stage.first + stage.count; ++i) {
			const Feature &f = features_[std::size_t(stumps_[std::size_t(i)].feature)];
			Node &n = nodes_[std::size_t(i)];
			for (int k = 0; k < (f.weight[2] != 0.0f ? 3 : 2); ++k) {
				const cv::Rect &r = f.rect[k];
				const cv::Point at[4] = {r.tl(),
							 {r.x + r.width, r.y},
							 {r.x, r.y + r.height},
							 r.br()};
				for (int q = 0; q < 4; ++q) {
					const auto begin =
						stage_corners_.begin() + stage.corner_first;
					const auto it =
						std::find(begin, stage_corners_.end(), at[q]);
					n.c[k][q] = std::uint16_t(it - begin);
					if (it == stage_corners_.end())
						stage_corners_.push_back(at[q]);
				}
				named += 4;
			}
			if (f.weight[2] == 0.0f)
				std::fill(&n.c[2][0], &n.c[2][0] + 4, std::uint16_t(0));
		}
		stage.corner_count = int(stage_corners_.size()) - stage.corner_first;
		stage.shared = stage.corner_count <= max_shared_corners &&
			       5 * stage.corner_count < 4 * named;
	}
	corner_offsets_.resize(stage_corners_.size());
}

void HaarCascade::set_stride(int stride)
{
	stride_ = stride;
	corners(cv::Rect(1, 1, window_.width - 2, window_.height - 2), stride, norm_);
	for (std::size_t i = 0; i < stage_corners_.size(); ++i)
		corner_offsets_[i] = stage_corners_[i].y * stride + stage_corners_[i].x;
	for (std::size_t i = 0; i < stumps_.size(); ++i) {
		const Feature &f = features_[std::size_t(stumps_[i].feature)];
		Node &n = nodes_[i];
		for (int k = 0; k < 3; ++k) {
			corners(f.rect[k], stride, n.o[k]);
			n.weight[k] = f.weight[k];
		}
		n.three = f.weight[2] != 0.0f;
		n.threshold = stumps_[i].threshold;
		n.left = stumps_[i].left;
		n.right = stumps_[i].right;
	}
}

void HaarCascade::reserve(cv::Size max_size)
{
	if (workers_.empty())
		workers_.resize(1);
	if (max_size.width <= capacity_.width && max_size.height <= capacity_.height)
		return;
	capacity_.width = std::max(capacity_.width, max_size.width);
	capacity_.height = std::max(capacity_.height, max_size.height);
	for (Worker &w : workers_)
		size_worker(w);
	if (!stumps_.empty())
		set_stride(capacity_.width + 1);
	scales_.reserve(256);
}

void HaarCascade::size_worker(Worker &w) const
{
	const std::size_t cw = std::size_t(capacity_.width), ch = std::size_t(capacity_.height);
	w.scaled.resize(cw * ch);
	w.rows.resize(2 * cw);
	w.x_offset.resize(cw);
	w.x_coeff.resize(cw);
	// A row of windows is loaded eight at a time, up to seven past its last window (and
	// at step 2, 16 corners a group, one more): room for them past the last row.
	w.sum.resize((cw + 1) * (ch + 1) + 16);
	w.sq.resize((cw + 1) * (ch + 1) + 16);
	w.norm_row.resize(cw + 8);
	w.gate_row.resize(cw + 8);
	// Windows of one scale: at most every other position both ways below a factor of 2,
	// and every position of an image at most half as large from 2 on.
	// (And up to 7 more, later_stages' groups of eight.)
	const std::size_t windows = (cw / 2 + 1) * (ch / 2 + 1) + 7;
	w.live_offset.resize(windows);
	w.live_norm.resize(windows);
	w.pass.resize(std::max(windows, cw));
	w.found.reserve(bound_);
}

namespace
{

// The value OpenCV's stump compares: its feature's weighted rectangle sums in float, in
// that order, times the window's 1/sigma.
inline float stump_value(const std::int32_t *sum, const int (&o)[3][4], const float (&w)[3],
			 bool three, float norm)
{
	float v = w[0] * float(rect_sum(sum, o[0])) + w[1] * float(rect_sum(sum, o[1]));
	if (three)
		v += w[2] * float(rect_sum(sum, o[2]));
	return v * norm;
}

// The stage's sum for the window at p, OpenCV's: each stump's leaf added in order, in double.
double stage_sum(const std::int32_t *p, const HaarCascade::Node *node, int count, float norm)
{
	double t = 0.0;
	for (const HaarCascade::Node *end = node + count; node != end; ++node)
		t += stump_value(p, node->o, node->weight, node->three, norm) < node->threshold
			     ? node->left
			     : node->right;
	return t;
}

} // namespace

// Row y + 1 of the integral images of pixels and of their squares from row y's and image
// row y (p, w pixels): the running sums along the row added to the row above.
void HaarCascade::integral_row(const std::uint8_t *p, int w, const std::int32_t *sum_above,
			       const std::uint32_t *sq_above, std::int32_t *sum_row,
			       std::uint32_t *sq_row) const
{
#if defined(HANDTRACK_HAAR_VECTOR)
	if (simd_) {
		simd::HANDTRACK_HAAR_VECTOR(haar_integral_row)(p, w, sum_above, sq_above, sum_row,
							       sq_row);
		return;
	}
#endif
	std::int32_t rs = 0;
	std::uint32_t rq = 0;
	sum_row[0] = 0;
	sq_row[0] = 0;
	for (int x = 0; x < w; ++x) {
		const std::uint32_t v = p[x];
		rs += std::int32_t(v);
		rq += v * v;
		sum_row[x + 1] = sum_above[x + 1] + rs;
		sq_row[x + 1] = sq_above[x + 1] + rq;
	}
}

// The variance gate for a row of n windows (window j at sum_row + j * step): each one's
// 1/sigma over the inner rectangle, OpenCV's, and whether it lets the window in (a window
// it refuses gets 1/sigma 1, unused).
void HaarCascade::gate_row(const std::int32_t *sum_row, const std::uint32_t *sq_row, int step,
			   float *norm, std::uint8_t *gate, std::size_t n) const
{
	std::size_t j = 0;
#if defined(HANDTRACK_HAAR_VECTOR)
	if (simd_)
		j = simd::HANDTRACK_HAAR_VECTOR(haar_gate_row)(sum_row, sq_row, step, norm_,
							       norm_area_, n, norm, gate);
#endif
	for (; j < n; ++j) {
		const std::int32_t s = rect_sum(sum_row + j * std::size_t(step), norm_);
		const std::uint32_t q = rect_sum(sq_row + j * std::size_t(step), norm_);
		const double nf = norm_area_ * double(q) - double(s) * double(s);
		const bool positive = nf > 0.0;
		const float nv = float(1.0 / std::sqrt(positive ? nf : 1.0));
		gate[j] = positive && norm_area_ * double(nv) < 1e-1;
		norm[j] = nv;
	}
}

void HaarCascade::stage_over(const std::int32_t *sum, const int *offset, int step,
			     const float *norm, std::uint8_t *pass, std::size_t n,
			     const Stage &stage) const
{
	const Node *node = nodes_.data() + stage.first;
	std::size_t j = 0;
#if defined(HANDTRACK_HAAR_VECTOR)
	if (simd_)
		j = simd::HANDTRACK_HAAR_VECTOR(haar_stage)(
			sum, offset, step, norm, pass, n, node, stage.count, stage.threshold,
			stage.shared ? corner_offsets_.data() + stage.corner_first : nullptr,
			stage.corner_count);
#else
	(void)step;
#endif
	for (; j < n; ++j)
		pass[j] =
			!(stage_sum(sum + offset[j], node, stage.count, norm[j]) < stage.threshold);
}

void HaarCascade::stage_row(const std::int32_t *row, int step, const float *norm,
			    std::uint8_t *pass, std::size_t n, const Stage &stage) const
{
	const Node *node = nodes_.data() + stage.first;
	std::size_t j = 0;
#if defined(HANDTRACK_HAAR_VECTOR)
	if (simd_)
		j = simd::HANDTRACK_HAAR_VECTOR(haar_stage_row)(row, step, norm, pass, n, node,
								stage.count, stage.threshold);
#endif
	for (; j < n; ++j)
		pass[j] = !(stage_sum(row + j * std::size_t(step), node, stage.count, norm[j]) <
			    stage.threshold);
}

bool HaarCascade::simd_available()
{
#if defined(HANDTRACK_HAAR_AVX2)
	return isa_available(Isa::Avx2);
#elif defined(HANDTRACK_HAAR_NEON)
	return true; // NEON is part of AArch64 itself
#else
	return false;
#endif
}

// OpenCV's runAt from stage 1 on, for the live windows (those its first stage accepted
// and its scan did not skip), a stage at a time over all of them: each window's sum runs
// over its stumps in order as in OpenCV, and the windows keep their order. Returns how
// many every stage accepts, left at the front of the lists.
std::size_t HaarCascade::later_stages(const std::int32_t *sum, int step, int *offset, float *norm,
				      std::uint8_t *pass, std::size_t live) const
{
	for (std::size_t si = 1; si < stages_.size() && live > 0; ++si) {
		const Stage &stage = stages_[si];
		// With the vector stumps, the lists run on to whole groups of eight with copies
		// of a live window (their results unused), so that no stage ends in a scalar
		// tail.
		std::size_t lanes = live;
		if (simd_) {
			lanes = (live + 7) / 8 * 8;
			std::fill(offset + live, offset + lanes, offset[0]);
			std::fill(norm + live, norm + lanes, norm[0]);
		}
		stage_over(sum, offset, step, norm, pass, lanes, stage);
		std::size_t kept = 0;
		for (std::size_t j = 0; j < live; ++j)
			if (pass[j]) {
				offset[kept] = offset[j];
				norm[kept] = norm[j];
				++kept;
			}
		live = kept;
	}
	return live;
}

void HaarCascade::detect(const cv::Mat &grey, std::vector<cv::Rect> &out, double scale_factor,
			 int min_neighbors, cv::Size min_size, cv::Size max_size, RowPool *pool)
{
	out.clear();
	if (empty() || grey.empty() || grey.type() != CV_8UC1 || !(scale_factor > 1.0))
		return;
	const cv::Size image = grey.size();
	if (max_size.width == 0 || max_size.height == 0)
		max_size = image;
	if (image.width < window_.width || image.height < window_.height)
		return;
	reserve(image);
	const int threads = pool ? std::max(pool->threads(), 1) : 1;
	while (workers_.size() < std::size_t(threads)) {
		workers_.emplace_back();
		size_worker(workers_.back());
	}

	// The factors as OpenCV lists them: double products, kept as float; those whose
	// window (rounded from the float) lies within min/max; else the one nearest min_size.
	scales_.clear();
	bool past_max = false;
	int listed = 0;
	double nearest = 0.0;
	float nearest_factor = 1.0f;
	std::size_t bound = 0;
	for (double factor = 1.0;; factor *= scale_factor) {
		const int ww = cvRound(window_.width * factor),
			  wh = cvRound(window_.height * factor);
		// The bound on candidates goes on over the capacity, which no later image exceeds.
		if (ww > capacity_.width || wh > capacity_.height)
			break;
		const float f = float(factor);
		const int cw = cvRound(capacity_.width / f) + 1 - window_.width;
		const int ch = cvRound(capacity_.height / f) + 1 - window_.height;
		const int step = f >= 2 ? 1 : 2;
		if (cw > 0 && ch > 0)
			bound += std::size_t((cw + step - 1) / step) *
				 std::size_t((ch + step - 1) / step);
		if (ww > image.width || wh > image.height)
			continue;
		const cv::Size win(cvRound(window_.width * f), cvRound(window_.height * f));
		const double d =
			double((min_size.width - win.width) * (min_size.width - win.width) +
			       (min_size.height - win.height) * (min_size.height - win.height));
		if (listed == 0 || nearest > d) {
			nearest = d;
			nearest_factor = f;
		}
		++listed;
		if (win.width > max_size.width || win.height > max_size.height)
			past_max = true;
		if (past_max || win.width < min_size.width || win.height < min_size.height)
			continue;
		scales_.push_back(Scale{f, {}, 0, 0, 0, 0});
	}
	if (scales_.empty() && listed > 0)
		scales_.push_back(Scale{nearest_factor, {}, 0, 0, 0, 0});
	if (scales_.empty())
		return;
	// The bound over every factor at the capacity holds for any smaller image at this
	// scale factor, so a later call does not grow these. Any worker may find them all.
	if (candidates_.capacity() < bound) {
		bound_ = std::max(bound_, bound);
		for (Worker &w : workers_)
			w.found.reserve(bound);
		candidates_.reserve(bound);
		parent_.reserve(bound);
		rank_.reserve(bound);
		label_.reserve(bound);
		count_.reserve(bound);
		totals_.reserve(bound);
	}

	// OpenCV cuts each scale's rows into stripes, as many as the first scale's windows
	// across / 32, and the stripes together may end short of the last row of windows: the
	// scan stops where they end.
	const int first_width = cvRound(image.width / scales_[0].factor) + 1 - window_.width;
	const int stripes = cvCeil(std::max(first_width, 0) / 32.);
	std::size_t kept = 0;
	for (Scale s : scales_) {
		s.size =
			cv::Size(cvRound(image.width / s.factor), cvRound(image.height / s.factor));
		const int step = s.factor >= 2 ? 1 : 2;
		const int rows = std::max(s.size.height + 1 - window_.height, 0);
		const int stripe =
			stripes > 0 ? std::max((rows / step + stripes - 1) / stripes, 1) * step : 0;
		s.row_end = std::min(stripes * stripe, rows);
		if (s.row_end > 0)
			scales_[kept++] = s;
	}
	scales_.resize(kept);

	for (Worker &w : workers_)
		w.found.clear();
	const int n = int(scales_.size());
	if (threads == 1 || n < 2) {
		for (Scale &s : scales_) {
			s.worker = 0;
			scan_scale(workers_[0], grey, s);
		}
	} else {
		// Largest first, each band taking the next scale as it finishes one: the scales'
		// costs differ too much for fixed shares.
		std::atomic<int> next{0};
		auto body = [&](int band, int, int) {
			for (int i; (i = next.fetch_add(1, std::memory_order_relaxed)) < n;) {
				scales_[std::size_t(i)].worker = band;
				scan_scale(workers_[std::size_t(band)], grey,
					   scales_[std::size_t(i)]);
			}
		};
		pool->run(threads, body);
	}
	// Scale after scale, each in row-major order: OpenCV's one-thread order.
	candidates_.clear();
	for (const Scale &s : scales_) {
		const auto first =
			workers_[std::size_t(s.worker)].found.begin() + std::ptrdiff_t(s.first);
		candidates_.insert(candidates_.end(), first, first + std::ptrdiff_t(s.count));
	}
	group(min_neighbors, image, out);
}

// One scale: the image resized, its integral images, then the rows of windows through the
// variance gate and the first stage a row at a time, and the later stages over the windows
// still in. Appends those that pass every stage to w.found.
void HaarCascade::scan_scale(Worker &w, const cv::Mat &grey, Scale &scale) const
{
	linear_exact_resize(grey, scale.size, w.scaled.data(), w.rows.data(), w.x_offset.data(),
			    w.x_coeff.data(), simd_);
	const int iw = scale.size.width, ih = scale.size.height, stride = stride_;
	// Integral images of the scaled image, rows of stride_; the squares in 32 bits
	// wrap as OpenCV's CV_32S square sums do, and a window's difference comes out exact.
	std::int32_t *sum = w.sum.data();
	std::uint32_t *sq = w.sq.data();
	std::fill(sum, sum + iw + 1, 0);
	std::fill(sq, sq + iw + 1, 0u);
	for (int y = 0; y < ih; ++y)
		integral_row(w.scaled.data() + std::size_t(y) * iw, iw,
			     sum + std::size_t(y) * stride, sq + std::size_t(y) * stride,
			     sum + std::size_t(y + 1) * stride, sq + std::size_t(y + 1) * stride);
	const int step = scale.factor >= 2 ? 1 : 2;
	const int windows = (std::max(iw + 1 - window_.width, 0) + step - 1) / step;
	const int y_end = std::min(std::max(ih + 1 - window_.height, 0), scale.row_end);
	float *norm = w.norm_row.data();
	std::uint8_t *gate = w.gate_row.data();
	std::uint8_t *pass = w.pass.data();
	int *live_offset = w.live_offset.data();
	float *live_norm = w.live_norm.data();
	const Stage &first = stages_[0];
	const std::size_t lanes = simd_ ? (std::size_t(windows) + 7) / 8 * 8 : std::size_t(windows);
	std::size_t live = 0;
	for (int y = 0; y < y_end; y += step) {
		const std::int32_t *srow = sum + std::size_t(y) * stride;
		const std::uint32_t *qrow = sq + std::size_t(y) * stride;
		// Every window of the row through the variance gate and the first stage, which
		// is what most windows end at; a window's result does not depend on which
		// others are evaluated, so OpenCV's skip after a first-stage reject is applied
		// afterwards. The vector kernels run on to a whole group of eight past the last
		// window (results unused; the integral images leave room).
		gate_row(srow, qrow, step, norm, gate, lanes);
		stage_row(srow, step, norm, pass, lanes, first);
		for (int i = 0; i < windows; ++i) {
			if (!gate[i])
				continue;
			if (!pass[i]) {
				++i; // OpenCV's skip of the next window
				continue;
			}
			live_offset[live] = y * stride + i * step;
			live_norm[live] = norm[i];
			++live;
		}
	}
	live = later_stages(sum, step, live_offset, live_norm, pass, live);
	const cv::Size win(cvRound(window_.width * scale.factor),
			   cvRound(window_.height * scale.factor));
	scale.first = w.found.size();
	scale.count = live;
	for (std::size_t j = 0; j < live; ++j) {
		const int o = live_offset[j];
		const int x = o % stride, y = o / stride;
		w.found.emplace_back(cvRound(x * scale.factor), cvRound(y * scale.factor),
				     win.width, win.height);
	}
}

void HaarCascade::group(int min_neighbors, cv::Size image, std::vector<cv::Rect> &out)
{
	const int n = int(candidates_.size());
	const cv::Rect frame(0, 0, image.width, image.height);
	// OpenCV keeps every candidate (then clips) when it does not group.
	if (min_neighbors <= 0 || n == 0) {
		for (const cv::Rect &r : candidates_) {
			const cv::Rect c = r & frame;
			if (c.area() > 0)
				out.push_back(c);
		}
		return;
	}
	const cv::Rect *c = candidates_.data();
	parent_.resize(std::size_t(n));
	rank_.resize(std::size_t(n));
	for (int i = 0; i < n; ++i) {
		parent_[std::size_t(i)] = i;
		rank_[std::size_t(i)] = 0;
	}
	auto root = [&](int i) {
		while (parent_[std::size_t(i)] != i) {
			parent_[std::size_t(i)] = parent_[std::size_t(parent_[std::size_t(i)])];
			i = parent_[std::size_t(i)];
		}
		return i;
	};
	// Classes are the connected parts of the similarity graph (cv::partition with
	// SimilarRects), whatever the order of the unions.
	for (int i = 0; i < n; ++i) {
		const cv::Rect &a = c[i];
		for (int j = i + 1; j < n; ++j) {
			const cv::Rect &b = c[j];
			const double delta =
				group_eps *
				(std::min(a.width, b.width) + std::min(a.height, b.height)) * 0.5;
			if (std::abs(a.x - b.x) <= delta && std::abs(a.y - b.y) <= delta &&
			    std::abs(a.x + a.width - b.x - b.width) <= delta &&
			    std::abs(a.y + a.height - b.y - b.height) <= delta) {
				int ra = root(i), rb = root(j);
				if (ra == rb)
					continue;
				if (rank_[std::size_t(ra)] < rank_[std::size_t(rb)])
					std::swap(ra, rb);
				parent_[std::size_t(rb)] = ra;
				if (rank_[std::size_t(ra)] == rank_[std::size_t(rb)])
					++rank_[std::size_t(ra)];
			}
		}
	}
	// Numbered in order of each class's first candidate, as cv::partition numbers them.
	label_.resize(std::size_t(n));
	std::fill(label_.begin(), label_.end(), -1);
	int classes = 0;
	count_.clear();
	totals_.clear();
	for (int i = 0; i < n; ++i) {
		const int r = root(i);
		if (label_[std::size_t(r)] < 0) {
			label_[std::size_t(r)] = classes++;
			count_.push_back(0);
			totals_.emplace_back(0, 0, 0, 0);
		}
		const int k = label_[std::size_t(r)];
		cv::Rect &t = totals_[std::size_t(k)];
		t.x += c[i].x;
		t.y += c[i].y;
		t.width += c[i].width;
		t.height += c[i].height;
		++count_[std::size_t(k)];
	}
	// Means in float, rounded to nearest even, as groupRectangles takes them.
	for (int k = 0; k < classes; ++k) {
		cv::Rect &t = totals_[std::size_t(k)];
		const float s = 1.f / float(count_[std::size_t(k)]);
		t = cv::Rect(cvRound(float(t.x) * s), cvRound(float(t.y) * s),
			     cvRound(float(t.width) * s), cvRound(float(t.height) * s));
	}
	for (int i = 0; i < classes; ++i) {
		const int n1 = count_[std::size_t(i)];
		if (n1 <= min_neighbors)
			continue;
		const cv::Rect &r1 = totals_[std::size_t(i)];
		bool inside = false;
		for (int j = 0; j < classes && !inside; ++j) {
			const int n2 = count_[std::size_t(j)];
			if (j == i || n2 <= min_neighbors)
				continue;
			const cv::Rect &r2 = totals_[std::size_t(j)];
			const int dx = cvRound(r2.width * group_eps),
				  dy = cvRound(r2.height * group_eps);
			inside = r1.x >= r2.x - dx && r1.y >= r2.y - dy &&
				 r1.x + r1.width <= r2.x + r2.width + dx &&
				 r1.y + r1.height <= r2.y + r2.height + dy &&
				 (n2 > std::max(3, n1) || n1 < 3);
		}
		if (inside)
			continue;
		const cv::Rect clipped = r1 & frame;
		if (clipped.area() > 0)
			out.push_back(clipped);
	}
}

} // namespace handtrack
