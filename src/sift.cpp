#include "handtrack/sift.hpp"

#include "simd/avx2_clones.hpp"

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstddef>
#include <cstdlib>
#include <cstring>
#include <new>

namespace handtrack
{

namespace
{

// The vector loops are also built for AVX2 (src/simd/avx2_clones.hpp); -ffp-contract=off
// keeps both builds' results the same, operation for operation (HANDTRACK_SIFT_PLAIN builds
// the plain ones alone, to compare).
#if defined(HANDTRACK_SIFT_PLAIN)
#define HANDTRACK_SIFT_CLONES
#else
#define HANDTRACK_SIFT_CLONES HANDTRACK_AVX2_CLONES
#endif

constexpr int kBorder = 5;        // no extremum closer to an octave's edge (Lowe's code, OpenCV)
constexpr int kMaxSteps = 5;      // sub-pixel refinement steps
constexpr int kOriBins = 36;      // orientation histogram
constexpr float kOriSigma = 1.5f; // its Gaussian window, in keypoint scales
constexpr float kOriRadius = 3 * kOriSigma;
constexpr float kOriPeak = 0.8f;
constexpr int kCells = 4;    // descriptor cells per side
constexpr int kDescBins = 8; // orientation bins per cell
constexpr int kDescLength = kCells * kCells * kDescBins;
constexpr float kCellScale = 3.f; // cell width in keypoint scales
constexpr float kDescClip = 0.2f;
constexpr float kDescScale = 512.f;
constexpr double kInitSigma = 0.5; // the blur the input is assumed to have

int round_half_even(float v)
{
	return int(std::lrint(v));
}

int round_half_even(double v)
{
	return int(std::lrint(v));
}

// Reflect-101 (as cv::BORDER_REFLECT_101, repeated for images narrower than the kernel).
int reflect(int p, int n)
{
	if (n == 1)
		return 0;
	while (p < 0 || p >= n)
		p = p < 0 ? -p : 2 * n - 2 - p;
	return p;
}

// A Gaussian of standard deviation sigma over the taps cv::GaussianBlur gives a float image
// for Size(): radius round(4 sigma), weights normalised to sum 1.
void make_kernel(double sigma, std::vector<float> &taps, int &radius)
{
	const int size = (round_half_even(sigma * 8 + 1)) | 1;
	radius = size / 2;
	std::vector<double> w(size_t(radius) + 1);
	double sum = 0;
	for (int i = 0; i <= radius; ++i) {
		w[size_t(i)] = std::exp(-double(i) * i / (2 * sigma * sigma));
		sum += i == 0 ? w[0] : 2 * w[size_t(i)];
	}
	taps.resize(size_t(radius) + 1);
	for (int i = 0; i <= radius; ++i)
		taps[size_t(i)] = float(w[size_t(i)] / sum);
}

// atan2(y, x) in degrees, 0..360, with Abramowitz and Stegun's 4.4.49 polynomial for atan on
// [0, 1] (error below 1e-5 rad): branch-free, so that the loop vectorises.
HANDTRACK_SIFT_CLONES void atan2_degrees(const float *y, const float *x, float *out, int n)
{
	constexpr float a1 = 0.9998660f, a3 = -0.3302995f, a5 = 0.1801410f, a7 = -0.0851330f,
			a9 = 0.0208351f;
	constexpr float pi = 3.14159265358979f;
	for (int i = 0; i < n; ++i) {
		const float ax = std::fabs(x[i]), ay = std::fabs(y[i]);
		const float lo = std::min(ax, ay), hi = std::max(ax, ay);
		const float t = lo / (hi + FLT_MIN);
		const float t2 = t * t;
		float a = t * (a1 + t2 * (a3 + t2 * (a5 + t2 * (a7 + t2 * a9))));
		a = ay > ax ? pi / 2 - a : a;
		a = x[i] < 0 ? pi - a : a;
		a = y[i] < 0 ? 2 * pi - a : a;
		out[i] = a * (180.f / pi);
	}
}

HANDTRACK_SIFT_CLONES void magnitudes(const float *y, const float *x, float *out, int n)
{
	for (int i = 0; i < n; ++i)
		out[i] = std::sqrt(x[i] * x[i] + y[i] * y[i]);
}

// The trilinear weights of descriptor samples (row and column bins, orientation in degrees,
// magnitude, window weight) over the 8 bins around each, and the first bin's index.
HANDTRACK_SIFT_CLONES void trilinear(const float *srow, const float *scol, const float *sori,
				     const float *smag, const float *sw, int n, float angle,
				     float *__restrict wt, int *__restrict bin_index)
{
	constexpr int stride_o = kDescBins + 2, stride_c = (kCells + 2) * stride_o;
	const float bins_per_degree = kDescBins / 360.f;
	for (int k = 0; k < n; ++k) {
		float rbin = srow[k], cbin = scol[k];
		float obin = (sori[k] - angle) * bins_per_degree;
		const float mag = smag[k] * sw[k];
		int r0 = int(rbin + 1) - 1, c0 = int(cbin + 1) - 1, o0 = int(obin + 16) - 16;
		r0 -= int(float(r0) > rbin);
		c0 -= int(float(c0) > cbin);
		o0 -= int(float(o0) > obin);
		rbin -= float(r0);
		cbin -= float(c0);
		obin -= float(o0);
		o0 = o0 < 0 ? o0 + kDescBins : o0;
		o0 = o0 >= kDescBins ? o0 - kDescBins : o0;
		const float v_r1 = mag * rbin, v_r0 = mag - v_r1;
		const float v_rc11 = v_r1 * cbin, v_rc10 = v_r1 - v_rc11;
		const float v_rc01 = v_r0 * cbin, v_rc00 = v_r0 - v_rc01;
		const float v111 = v_rc11 * obin, v110 = v_rc11 - v111;
		const float v101 = v_rc10 * obin, v100 = v_rc10 - v101;
		const float v011 = v_rc01 * obin, v010 = v_rc01 - v011;
		const float v001 = v_rc00 * obin, v000 = v_rc00 - v001;
		float *q = wt + 8 * k;
		q[0] = v000;
		q[1] = v001;
		q[2] = v010;
		q[3] = v011;
		q[4] = v100;
		q[5] = v101;
		q[6] = v110;
		q[7] = v111;
		bin_index[k] = (r0 + 1) * stride_c + (c0 + 1) * stride_o + o0;
	}
}

// A branch-free first test of a difference row against the 6 nearest neighbours, which most
// samples fail: f[c] is 1 for columns from..to-1 that pass (above threshold and at least all
// six, or below -threshold and at most all six).
HANDTRACK_SIFT_CLONES void candidates(const float *q, const float *pq, const float *nq,
				      std::ptrdiff_t s, int from, int to, float threshold,
				      std::uint8_t *__restrict f)
{
	for (int c = from; c < to; ++c) {
		const float v = q[c];
		const int high = (v > threshold) & (v >= q[c - 1]) & (v >= q[c + 1]) &
				 (v >= q[c - s]) & (v >= q[c + s]) & (v >= pq[c]) & (v >= nq[c]);
		const int low = (v < -threshold) & (v <= q[c - 1]) & (v <= q[c + 1]) &
				(v <= q[c - s]) & (v <= q[c + s]) & (v <= pq[c]) & (v <= nq[c]);
		f[c] = std::uint8_t(high | low);
	}
}

// One row of descriptor samples, columns jl..jl+count-1 about the keypoint's (at): gradient,
// rotated bin coordinates and window weight; those outside the grid weigh 0 (bins 0).
HANDTRACK_SIFT_CLONES void descriptor_row(const float *at, int w, int jl, int count, float ic,
					  float is, float cos_t, float sin_t, float wi,
					  const float *wj, float *__restrict gx,
					  float *__restrict gy, float *__restrict rb,
					  float *__restrict cb, float *__restrict ww)
{
	constexpr float half = kCells / 2 - 0.5f;
	for (int k = 0; k < count; ++k) {
		const int j = jl + k;
		const float c_rot = float(j) * cos_t - is;
		const float r_rot = float(j) * sin_t + ic;
		const float rbin = r_rot + half, cbin = c_rot + half;
		const bool inside = (rbin > -1) & (rbin < kCells) & (cbin > -1) & (cbin < kCells);
		gx[k] = at[j + 1] - at[j - 1];
		gy[k] = at[j - w] - at[j + w];
		rb[k] = inside ? rbin : 0.f;
		cb[k] = inside ? cbin : 0.f;
		ww[k] = inside ? wi * wj[j] : 0.f;
	}
}

// One row of orientation samples, columns jl..jl+count-1 about the keypoint's (at).
HANDTRACK_SIFT_CLONES void orientation_row(const float *at, int w, int jl, int count, float wi,
					   const float *wj, float *__restrict gx,
					   float *__restrict gy, float *__restrict ww)
{
	for (int k = 0; k < count; ++k) {
		const int j = jl + k;
		gx[k] = at[j + 1] - at[j - 1];
		gy[k] = at[j - w] - at[j + w];
		ww[k] = wi * wj[j];
	}
}

// cv::SIFT's keypoint order (KeyPointsFilter::removeDuplicatedSorted).
bool opencv_order(const cv::KeyPoint &a, const cv::KeyPoint &b)
{
	if (a.pt.x != b.pt.x)
		return a.pt.x < b.pt.x;
	if (a.pt.y != b.pt.y)
		return a.pt.y < b.pt.y;
	if (a.size != b.size)
		return a.size > b.size;
	if (a.angle != b.angle)
		return a.angle < b.angle;
	if (a.response != b.response)
		return a.response > b.response;
	return a.octave > b.octave;
}

} // namespace

int Sift::default_capacity(cv::Size max_image)
{
	return std::max(0, max_image.area()) / 16 + 256;
}

Sift::Sift(const SiftParams &params, cv::Size max_image)
    : params_(params), max_image_(std::max(max_image.width, 1), std::max(max_image.height, 1))
{
	layers_ = std::max(1, params_.octave_layers);
	capacity_ =
		params_.max_keypoints > 0 ? params_.max_keypoints : default_capacity(max_image_);

	const double sigma = params_.sigma;
	make_kernel(std::sqrt(std::max(sigma * sigma - kInitSigma * kInitSigma * 4, 0.01)),
		    base_kernel_.taps, base_kernel_.radius);
	// Image i has blur sigma k^i (k = 2^(1/layers)); each is blurred from the one before
	// by the difference (Lowe 2004 section 3).
	kernels_.resize(size_t(layers_) + 3);
	const double k = std::pow(2., 1. / layers_);
	int max_radius = base_kernel_.radius;
	for (int i = 1; i < layers_ + 3; ++i) {
		const double prev = std::pow(k, double(i - 1)) * sigma, total = prev * k;
		make_kernel(std::sqrt(total * total - prev * prev), kernels_[size_t(i)].taps,
			    kernels_[size_t(i)].radius);
		max_radius = std::max(max_radius, kernels_[size_t(i)].radius);
	}

	const size_t w = size_t(max_image_.width) * 2, h = size_t(max_image_.height) * 2;
	// Gaussian images 1..layers, and a scratch plane for image 0 (the octave's base) and
	// images layers + 1 and + 2, which only their differences read.
	// calloc's fresh pages: a plane is resident only as far as the regions given reach
	// (two Sifts, one per learning thread, would otherwise hold 7.4 MB from the start).
	const auto plane = [n = w * h] {
		Plane p(static_cast<float *>(std::calloc(n, sizeof(float))));
		if (!p)
			throw std::bad_alloc();
		return p;
	};
	for (size_t i = 0; i <= size_t(layers_); ++i)
		gauss_.push_back(plane());
	for (size_t i = 0; i < size_t(layers_) + 2; ++i)
		dog_.push_back(plane());
	tmp_.resize((2 * size_t(max_radius) + 1) * w); // the blur's ring
	column_row_.resize(w);
	doubled_rows_.resize(2 * w);
	row_.resize(w + 2 * size_t(max_radius));
	lines_.resize(2 * size_t(max_radius) + 1);
	emitted_.resize(w * h * size_t(layers_) / 8 + 1);
	flags_.resize(w);

	// The largest keypoint scale in octave pixels: layer + offset below layers + 1.
	const float max_scale = float(sigma * std::pow(2., double(layers_ + 1) / layers_));
	const int ori_radius = round_half_even(kOriRadius * max_scale) + 1;
	const int desc_radius = round_half_even(kCellScale * max_scale * 1.4142135623730951f *
						(kCells + 1) * 0.5f) +
				1;
	const int radius = std::max(ori_radius, desc_radius);
	const size_t samples = size_t(2 * radius + 1) * size_t(2 * radius + 1);
	for (auto *v : {&sx_, &sy_, &sw_, &srow_, &scol_, &sori_, &smag_})
		v->resize(samples);
	axis_w_.resize(size_t(radius) + 1);
	axis_full_.resize(2 * size_t(radius) + 1);
	sweights_.resize(8 * samples);
	sindex_.resize(samples);
	hist_.resize(4 * size_t(kCells + 2) * (kCells + 2) * (kDescBins + 2));
	ohist_.resize(kOriBins + 4);
	orient_hist_.resize(kOriBins);

	descriptors_.create(capacity_, kDescLength, CV_32F);
	visited_.resize(size_t(capacity_));
	row_tmp_.resize(kDescLength);
}

namespace
{

// The blur's row and column passes.

// out[x] = sum_j taps[|j|] centre[x + j] over -r..r (centre padded by r each side), taps
// four at a time so that out is read and written once per four.
HANDTRACK_SIFT_CLONES void blur_row(const float *centre, float *__restrict out, int w,
				    const float *taps, int r)
{
	int j = 1;
	if (r >= 3) {
		const float t0 = taps[0], t1 = taps[1], t2 = taps[2], t3 = taps[3];
		for (int x = 0; x < w; ++x)
			out[x] = t0 * centre[x] + t1 * (centre[x - 1] + centre[x + 1]) +
				 t2 * (centre[x - 2] + centre[x + 2]) +
				 t3 * (centre[x - 3] + centre[x + 3]);
		j = 4;
	} else {
		for (int x = 0; x < w; ++x)
			out[x] = taps[0] * centre[x];
	}
	for (; j + 3 <= r; j += 4) {
		const float t0 = taps[j], t1 = taps[j + 1], t2 = taps[j + 2], t3 = taps[j + 3];
		const float *c = centre;
		for (int x = 0; x < w; ++x)
			out[x] += t0 * (c[x - j] + c[x + j]) + t1 * (c[x - j - 1] + c[x + j + 1]) +
				  t2 * (c[x - j - 2] + c[x + j + 2]) +
				  t3 * (c[x - j - 3] + c[x + j + 3]);
	}
	for (; j <= r; ++j) {
		const float t = taps[j];
		const float *left = centre - j, *right = centre + j;
		for (int x = 0; x < w; ++x)
			out[x] += t * (left[x] + right[x]);
	}
}

// The same down a column: line[j] is row y + j (j in -r..r, borders already reflected).
// With below (the image blurred), also diff = out - below: the difference of Gaussians
// while the row is in cache.
HANDTRACK_SIFT_CLONES void blur_column(const float *const *line, float *__restrict out, int w,
				       const float *taps, int r, const float *below,
				       float *__restrict diff)
{
	int j = 1;
	const float *__restrict centre = line[0];
	if (r >= 3) {
		const float t0 = taps[0], t1 = taps[1], t2 = taps[2], t3 = taps[3];
		const float *__restrict u1 = line[-1], *__restrict d1 = line[1];
		const float *__restrict u2 = line[-2], *__restrict d2 = line[2];
		const float *__restrict u3 = line[-3], *__restrict d3 = line[3];
		for (int x = 0; x < w; ++x)
			out[x] = t0 * centre[x] + t1 * (u1[x] + d1[x]) + t2 * (u2[x] + d2[x]) +
				 t3 * (u3[x] + d3[x]);
		j = 4;
	} else {
		for (int x = 0; x < w; ++x)
			out[x] = taps[0] * centre[x];
	}
	for (; j + 3 <= r; j += 4) {
		const float t0 = taps[j], t1 = taps[j + 1], t2 = taps[j + 2], t3 = taps[j + 3];
		const float *__restrict u0 = line[-j], *__restrict d0 = line[j];
		const float *__restrict u1 = line[-j - 1], *__restrict d1 = line[j + 1];
		const float *__restrict u2 = line[-j - 2], *__restrict d2 = line[j + 2];
		const float *__restrict u3 = line[-j - 3], *__restrict d3 = line[j + 3];
		for (int x = 0; x < w; ++x)
			out[x] += t0 * (u0[x] + d0[x]) + t1 * (u1[x] + d1[x]) +
				  t2 * (u2[x] + d2[x]) + t3 * (u3[x] + d3[x]);
	}
	for (; j <= r; ++j) {
		const float t = taps[j];
		const float *__restrict up = line[-j], *__restrict down = line[j];
		for (int x = 0; x < w; ++x)
			out[x] += t * (up[x] + down[x]);
	}
	if (diff != nullptr)
		for (int x = 0; x < w; ++x)
			diff[x] = out[x] - below[x];
}

} // namespace

// Separable Gaussian, reflect-101 borders; dst may be src (the row pass reads a source row
// before the output row over it is written). With dog, also dog = dst - src.
void Sift::blur(const float *src, float *dst, int w, int h, const Kernel &k, float *dog)
{
	const int r = k.radius;
	const float *taps = k.taps.data();
	float *pad = row_.data();
	// The row pass's output lives in a ring of 2r + 1 rows, which stays in cache: output
	// row y reads rows y - r..y + r reflected, all within [max(0, y - r), min(h - 1, y + r)],
	// so source row sr can use slot sr mod 2r + 1.
	const int slots = 2 * r + 1;
	int done = 0; // source rows through the row pass
	const float **line = lines_.data() + r;
	for (int y = 0; y < h; ++y) {
		for (; done <= std::min(h - 1, y + r); ++done) {
			const float *in = src + size_t(done) * w;
			std::memcpy(pad + r, in, sizeof(float) * size_t(w));
			for (int i = 1; i <= r; ++i) {
				pad[r - i] = in[reflect(-i, w)];
				pad[r + w - 1 + i] = in[reflect(w - 1 + i, w)];
			}
			blur_row(pad + r, tmp_.data() + size_t(done % slots) * w, w, taps, r);
		}
		for (int j = -r; j <= r; ++j)
			line[j] = tmp_.data() + size_t(reflect(y + j, h) % slots) * w;
		const size_t at = size_t(y) * w;
		if (dst == src && dog != nullptr) {
			// In place: the difference needs the source row, which the row pass no
			// longer reads.
			blur_column(line, column_row_.data(), w, taps, r, src + at, dog + at);
			std::memcpy(dst + at, column_row_.data(), sizeof(float) * size_t(w));
		} else {
			blur_column(line, dst + at, w, taps, r, src + at, dog ? dog + at : nullptr);
		}
	}
}

int Sift::detect_and_compute(const cv::Mat &grey, std::vector<cv::KeyPoint> &keypoints,
			     cv::Mat &descriptors)
{
	keypoints.clear();
	dropped_ = 0;
	weakest_ = -1;
	if (grey.type() != CV_8UC1 || grey.cols > max_image_.width ||
	    grey.rows > max_image_.height) {
		descriptors = cv::Mat();
		return -1;
	}
	if (keypoints.capacity() < size_t(capacity_))
		keypoints.reserve(size_t(capacity_));
	out_ = &keypoints;

	const int w0 = grey.cols * 2, h0 = grey.rows * 2;
	if (grey.empty() || std::min(w0, h0) <= 2 * kBorder) {
		descriptors = descriptors_.rowRange(0, 0);
		return 0;
	}

	// The doubled image (octave -1), bilinear as cv::resize INTER_LINEAR: sample x of the
	// doubled row reads the input at x / 2 - 1/4, the edges replicated.
	const auto doubled_row = [&](int y, float *out) {
		const std::uint8_t *in = grey.ptr<std::uint8_t>(y);
		const int n = grey.cols;
		out[0] = in[0];
		for (int x = 1; x < n; ++x) {
			out[2 * x - 1] = 0.75f * float(in[x - 1]) + 0.25f * float(in[x]);
			out[2 * x] = 0.25f * float(in[x - 1]) + 0.75f * float(in[x]);
		}
		out[2 * n - 1] = in[n - 1];
	};
	float *base = gauss_[0].get();
	float *ra = doubled_rows_.data(), *rb = doubled_rows_.data() + w0;
	for (int y = 0; y < h0; ++y) {
		const int i = y / 2;
		float *out = base + size_t(y) * w0;
		if (y % 2 == 0 && i > 0) {
			doubled_row(i - 1, ra);
			doubled_row(i, rb);
			for (int x = 0; x < w0; ++x)
				out[x] = 0.25f * ra[x] + 0.75f * rb[x];
		} else if (y % 2 == 1 && i + 1 < grey.rows) {
			doubled_row(i, ra);
			doubled_row(i + 1, rb);
			for (int x = 0; x < w0; ++x)
				out[x] = 0.75f * ra[x] + 0.25f * rb[x];
		} else {
			doubled_row(i, out);
		}
	}
	blur(base, base, w0, h0, base_kernel_);

	const int octaves =
		round_half_even(std::log(double(std::min(w0, h0))) / std::log(2.) - 2) + 1;
	const float threshold = std::floor(0.5 * params_.contrast_threshold / layers_ * 255);
	int w = w0, h = h0;
	for (int o = 0; o < octaves && std::min(w, h) > 2 * kBorder; ++o) {
		// Image i in plane i for 1..layers, else in the scratch plane 0: image 0 is read
		// last by the blur into image 1, and layers + 1 by the blur into layers + 2 (in
		// place).
		const auto image = [&](int i) {
			return gauss_[i <= layers_ ? size_t(i) : 0].get();
		};
		for (int i = 1; i < layers_ + 3; ++i)
			blur(image(i - 1), image(i), w, h, kernels_[size_t(i)],
			     dog_[size_t(i) - 1].get());
		const size_t n = size_t(w) * size_t(h);
		// The next octave starts from the image of twice the base blur, every other
		// pixel, in the scratch plane: no later step of this octave reads it.
		const int nw = w / 2, nh = h / 2;
		if (o + 1 < octaves) {
			const float *src = gauss_[size_t(layers_)].get();
			float *dst = gauss_[0].get();
			for (int y = 0; y < nh; ++y)
				for (int x = 0; x < nw; ++x)
					dst[size_t(y) * nw + x] = src[size_t(2 * y) * w + 2 * x];
		}

		std::memset(emitted_.data(), 0, n * size_t(layers_) / 8 + 1);
		for (int layer = 1; layer <= layers_; ++layer) {
			const float *prev = dog_[size_t(layer) - 1].get();
			const float *cur = dog_[size_t(layer)].get();
			const float *next = dog_[size_t(layer) + 1].get();
			for (int r = kBorder; r < h - kBorder; ++r) {
				const size_t row = size_t(r) * w;
				// A first test against the 6 nearest neighbours, which
				// most samples fail; the survivors are tested against all 26.
				candidates(cur + row, prev + row, next + row, w, kBorder,
					   w - kBorder, threshold, flags_.data());
				const int end = w - kBorder;
				for (int c = kBorder; c < end; ++c) {
					if (c + 8 <= end) {
						std::uint64_t eight;
						std::memcpy(&eight, flags_.data() + c, 8);
						if (eight == 0) {
							c += 7;
							continue;
						}
					}
					if (!flags_[size_t(c)])
						continue;
					const size_t p = row + size_t(c);
					const float v = cur[p];
					const std::ptrdiff_t s = w;
					bool extremum = true;
					for (const float *img : {prev, cur, next}) {
						const float *q = img + p;
						if (v > 0 ? !(v >= q[-s - 1] && v >= q[-s + 1] &&
							      v >= q[s - 1] && v >= q[s + 1] &&
							      v >= q[-s] && v >= q[s] &&
							      v >= q[-1] && v >= q[1] && v >= q[0])
							  : !(v <= q[-s - 1] && v <= q[-s + 1] &&
							      v <= q[s - 1] && v <= q[s + 1] &&
							      v <= q[-s] && v <= q[s] &&
							      v <= q[-1] && v <= q[1] &&
							      v <= q[0])) {
							extremum = false;
							break;
						}
					}
					if (!extremum)
						continue;
					Peak peak{o, layer, r, c, 0, 0, 0, 0};
					if (refine(w, h, peak))
						emit(peak, w, h);
				}
			}
		}
		w = nw;
		h = nh;
	}
	finish(keypoints);
	descriptors = descriptors_.rowRange(0, int(keypoints.size()));
	return int(keypoints.size());
}

// Lowe 2004 section 4: fit a quadratic to D around the sample, move to the neighbour the
// offset points to while it exceeds half a sample, then test contrast and edge response.
bool Sift::refine(int w, int h, Peak &p) const
{
	constexpr float img_scale = 1.f / 255;
	constexpr float d1 = img_scale * 0.5f, d2 = img_scale, dc = img_scale * 0.25f;
	const int L = layers_;
	const std::ptrdiff_t s = w;
	float xc = 0, xr = 0, xi = 0;
	int step = 0;
	for (; step < kMaxSteps; ++step) {
		const float *cur = dog_[size_t(p.layer)].get() + size_t(p.r) * s + size_t(p.c);
		const float *prev = dog_[size_t(p.layer) - 1].get() + size_t(p.r) * s + size_t(p.c);
		const float *next = dog_[size_t(p.layer) + 1].get() + size_t(p.r) * s + size_t(p.c);
		const float gx = (cur[1] - cur[-1]) * d1;
		const float gy = (cur[s] - cur[-s]) * d1;
		const float gs = (next[0] - prev[0]) * d1;
		const float v2 = cur[0] * 2;
		const float dxx = (cur[1] + cur[-1] - v2) * d2;
		const float dyy = (cur[s] + cur[-s] - v2) * d2;
		const float dss = (next[0] + prev[0] - v2) * d2;
		const float dxy = (cur[s + 1] - cur[s - 1] - cur[-s + 1] + cur[-s - 1]) * dc;
		const float dxs = (next[1] - next[-1] - prev[1] + prev[-1]) * dc;
		const float dys = (next[s] - next[-s] - prev[s] + prev[-s]) * dc;
		// Solve H x = g by Cramer's rule (H symmetric); a singular H gives x = 0.
		const double a = dxx, b = dxy, c = dxs, d = dyy, e = dys, f = dss;
		const double det = a * (d * f - e * e) - b * (b * f - e * c) + c * (b * e - d * c);
		double x0 = 0, x1 = 0, x2 = 0;
		if (det != 0) {
			const double inv = 1 / det;
			x0 = inv *
			     (gx * (d * f - e * e) - b * (gy * f - e * gs) + c * (gy * e - d * gs));
			x1 = inv *
			     (a * (gy * f - e * gs) - gx * (b * f - e * c) + c * (b * gs - gy * c));
			x2 = inv *
			     (a * (d * gs - gy * e) - b * (b * gs - gy * c) + gx * (b * e - d * c));
		}
		xc = float(-x0);
		xr = float(-x1);
		xi = float(-x2);
		if (std::fabs(xi) < 0.5f && std::fabs(xr) < 0.5f && std::fabs(xc) < 0.5f)
			break;
		constexpr float too_far = float(INT32_MAX / 3);
		if (std::fabs(xi) > too_far || std::fabs(xr) > too_far || std::fabs(xc) > too_far)
			return false;
		p.c += round_half_even(xc);
		p.r += round_half_even(xr);
		p.layer += round_half_even(xi);
		if (p.layer < 1 || p.layer > L || p.c < kBorder || p.c >= w - kBorder ||
		    p.r < kBorder || p.r >= h - kBorder)
			return false;
	}
	if (step >= kMaxSteps)
		return false;

	const float *cur = dog_[size_t(p.layer)].get() + size_t(p.r) * s + size_t(p.c);
	const float *prev = dog_[size_t(p.layer) - 1].get() + size_t(p.r) * s + size_t(p.c);
	const float *next = dog_[size_t(p.layer) + 1].get() + size_t(p.r) * s + size_t(p.c);
	const float gx = (cur[1] - cur[-1]) * d1;
	const float gy = (cur[s] - cur[-s]) * d1;
	const float gs = (next[0] - prev[0]) * d1;
	const float t = gx * xc + gy * xr + gs * xi;
	const float contrast = cur[0] * img_scale + t * 0.5f;
	if (std::fabs(contrast) * float(L) < float(params_.contrast_threshold))
		return false;
	// Principal curvatures (section 4.1): reject edges.
	const float v2 = cur[0] * 2;
	const float dxx = (cur[1] + cur[-1] - v2) * d2;
	const float dyy = (cur[s] + cur[-s] - v2) * d2;
	const float dxy = (cur[s + 1] - cur[s - 1] - cur[-s + 1] + cur[-s - 1]) * dc;
	const float tr = dxx + dyy, det = dxx * dyy - dxy * dxy;
	const float edge = float(params_.edge_threshold);
	if (det <= 0 || tr * tr * edge >= (edge + 1) * (edge + 1) * det)
		return false;
	p.xc = xc;
	p.xr = xr;
	p.xi = xi;
	p.contrast = contrast;
	return true;
}

// Lowe 2004 section 5: gradient orientations around the keypoint, weighted by magnitude and
// a Gaussian, in 36 bins, then smoothed with (1 4 6 4 1) / 16 around the circle.
float Sift::orientation_histogram(const float *img, int w, int h, int x, int y, int radius,
				  float weight_sigma)
{
	radius = std::min(radius, int(axis_w_.size()) - 1);
	const float scale = -1.f / (2.f * weight_sigma * weight_sigma);
	for (int i = 0; i <= radius; ++i)
		axis_w_[size_t(i)] = std::exp(float(i * i) * scale);
	for (int i = -radius; i <= radius; ++i)
		axis_full_[size_t(i + radius)] = axis_w_[size_t(std::abs(i))];
	int n = 0;
	for (int i = -radius; i <= radius; ++i) {
		const int yy = y + i;
		if (yy <= 0 || yy >= h - 1)
			continue;
		const int jl = std::max(-radius, 1 - x), jh = std::min(radius, w - 2 - x);
		if (jh < jl)
			continue;
		orientation_row(img + size_t(yy) * w + x, w, jl, jh - jl + 1,
				axis_w_[size_t(std::abs(i))], axis_full_.data() + radius,
				sx_.data() + n, sy_.data() + n, sw_.data() + n);
		n += jh - jl + 1;
	}
	atan2_degrees(sy_.data(), sx_.data(), sori_.data(), n);
	magnitudes(sy_.data(), sx_.data(), smag_.data(), n);
	float *t = ohist_.data() + 2;
	std::fill(ohist_.begin(), ohist_.end(), 0.f);
	for (int k = 0; k < n; ++k) {
		int bin = round_half_even(float(kOriBins) / 360.f * sori_[size_t(k)]);
		bin = bin >= kOriBins ? bin - kOriBins : bin < 0 ? bin + kOriBins : bin;
		t[bin] += sw_[size_t(k)] * smag_[size_t(k)];
	}
	t[-1] = t[kOriBins - 1];
	t[-2] = t[kOriBins - 2];
	t[kOriBins] = t[0];
	t[kOriBins + 1] = t[1];
	float top = 0;
	for (int i = 0; i < kOriBins; ++i) {
		orient_hist_[size_t(i)] = (t[i - 2] + t[i + 2]) * (1.f / 16) +
					  (t[i - 1] + t[i + 1]) * (4.f / 16) + t[i] * (6.f / 16);
		top = i == 0 ? orient_hist_[0] : std::max(top, orient_hist_[size_t(i)]);
	}
	return top;
}

// Lowe 2004 section 6: gradients in a window rotated to the keypoint's angle, in 4x4 cells
// of 3 scales, 8 orientation bins each, spread trilinearly, Gaussian weighted (sigma half
// the window); normalised, clipped at 0.2, normalised again and scaled to 0..255.
void Sift::descriptor(const float *img, int w, int h, cv::Point2f pt, float angle, float scale,
		      float *out)
{
	const int px = round_half_even(pt.x), py = round_half_even(pt.y);
	const float rad = angle * float(CV_PI / 180);
	float cos_t = std::cos(rad), sin_t = std::sin(rad);
	const float exp_scale = -1.f / (kCells * kCells * 0.5f);
	const float cell = kCellScale * scale;
	int radius = round_half_even(cell * 1.4142135623730951f * (kCells + 1) * 0.5f);
	radius = std::min(radius, int(std::sqrt(double(w) * w + double(h) * h)));
	radius = std::min(radius, int(axis_w_.size()) - 1);
	cos_t /= cell;
	sin_t /= cell;
	// The weight of a sample at (i, j) pixels: exp(-(i^2 + j^2) / cell^2 / (d^2 / 2)).
	for (int i = 0; i <= radius; ++i)
		axis_w_[size_t(i)] = std::exp(float(i * i) / (cell * cell) * exp_scale);
	for (int i = -radius; i <= radius; ++i)
		axis_full_[size_t(i + radius)] = axis_w_[size_t(std::abs(i))];

	int n = 0;
	const float half = kCells / 2 - 0.5f;
	for (int i = -radius; i <= radius; ++i) {
		const int r = py + i;
		if (r <= 0 || r >= h - 1)
			continue;
		const float *row = img + size_t(r) * w;
		const float wi = axis_w_[size_t(std::abs(i))];
		// The columns whose rotated coordinates can fall inside the grid, one sample
		// wider each side than exact, then tested exactly.
		int jl = std::max(-radius, 1 - px), jh = std::min(radius, w - 2 - px);
		const auto clamp_to = [&](float a, float b) { // a j + b in (-1, cells)
			if (std::fabs(a) < 1e-6f) {
				if (!(b > -1 && b < kCells))
					jh = jl - 1;
				return;
			}
			float lo = (-1 - b) / a, hi = (kCells - b) / a;
			if (a < 0)
				std::swap(lo, hi);
			jl = std::max(jl, int(std::floor(lo)) - 1);
			jh = std::min(jh, int(std::ceil(hi)) + 1);
		};
		clamp_to(cos_t, half - float(i) * sin_t);
		clamp_to(sin_t, half + float(i) * cos_t);
		// Every column of the interval, in a loop that vectorises: the few outside the
		// grid get weight 0 (and bins 0), adding exactly nothing to the histogram.
		const int count = jh - jl + 1;
		if (count <= 0)
			continue;
		descriptor_row(row + px, w, jl, count, float(i) * cos_t, float(i) * sin_t, cos_t,
			       sin_t, wi, axis_full_.data() + radius, sx_.data() + n,
			       sy_.data() + n, srow_.data() + n, scol_.data() + n, sw_.data() + n);
		n += count;
	}
	atan2_degrees(sy_.data(), sx_.data(), sori_.data(), n);
	magnitudes(sy_.data(), sx_.data(), smag_.data(), n);

	constexpr int stride_o = kDescBins + 2, stride_c = (kCells + 2) * stride_o;
	// Trilinear weights first, in a loop that vectorises (the floors by truncation of
	// positive values, corrected), then the scatter into the histogram.
	float *wt = sweights_.data();
	int *bin_index = sindex_.data();
	trilinear(srow_.data(), scol_.data(), sori_.data(), smag_.data(), sw_.data(), n, angle, wt,
		  bin_index);
	// Neighbouring samples mostly land in the same bins: four histograms, taken in turn,
	// keep each addition from waiting for the one before; summed after.
	constexpr int length = (kCells + 2) * stride_c;
	float *hist = hist_.data();
	std::fill(hist_.begin(), hist_.end(), 0.f);
	const auto add = [&](int k, float *into) {
		const float *q = wt + 8 * k;
		float *b = into + bin_index[k];
		b[0] += q[0];
		b[1] += q[1];
		b[stride_o] += q[2];
		b[stride_o + 1] += q[3];
		b[stride_c] += q[4];
		b[stride_c + 1] += q[5];
		b[stride_c + stride_o] += q[6];
		b[stride_c + stride_o + 1] += q[7];
	};
	int k = 0;
	for (; k + 4 <= n; k += 4) {
		add(k, hist);
		add(k + 1, hist + length);
		add(k + 2, hist + 2 * length);
		add(k + 3, hist + 3 * length);
	}
	for (; k < n; ++k)
		add(k, hist);
	for (int i = 0; i < length; ++i)
		hist[i] = (hist[i] + hist[i + length]) +
			  (hist[i + 2 * length] + hist[i + 3 * length]);
	// The orientation bins wrap around.
	for (int i = 0; i < kCells; ++i)
		for (int j = 0; j < kCells; ++j) {
			float *b = hist + (i + 1) * stride_c + (j + 1) * stride_o;
			b[0] += b[kDescBins];
			b[1] += b[kDescBins + 1];
			std::memcpy(out + (i * kCells + j) * kDescBins, b,
				    sizeof(float) * kDescBins);
		}
	float norm2 = 0;
	for (int k = 0; k < kDescLength; ++k)
		norm2 += out[k] * out[k];
	const float clip = std::sqrt(norm2) * kDescClip;
	norm2 = 0;
	for (int k = 0; k < kDescLength; ++k) {
		out[k] = std::min(out[k], clip);
		norm2 += out[k] * out[k];
	}
	const float f = kDescScale / std::max(std::sqrt(norm2), FLT_EPSILON);
	for (int k = 0; k < kDescLength; ++k)
		out[k] = std::min(255.f, std::max(0.f, std::nearbyint(out[k] * f)));
}

void Sift::emit(const Peak &p, int w, int h)
{
	// One refined position gives the same keypoints whichever extremum led to it: cv::SIFT
	// removes them as duplicates afterwards.
	const size_t at = (size_t(p.layer - 1) * h + size_t(p.r)) * w + size_t(p.c);
	const std::uint8_t bit = std::uint8_t(1u << (at % 8));
	if (emitted_[at / 8] & bit)
		return;
	emitted_[at / 8] |= bit;
	const float sigma = float(params_.sigma);
	const int L = layers_;
	const int o = p.octave;
	// In the doubled image's pixels first, as cv::SIFT computes them, then halved.
	const float size2 =
		sigma * std::pow(2.f, (float(p.layer) + p.xi) / float(L)) * float(1 << o) * 2;
	const cv::Point2f pt2((float(p.c) + p.xc) * float(1 << o),
			      (float(p.r) + p.xr) * float(1 << o));
	const int packed = o + (p.layer << 8) + (round_half_even((p.xi + 0.5f) * 255) << 16);

	const float *img = gauss_[size_t(p.layer)].get();
	const float scl = size2 * 0.5f / float(1 << o);
	const float top = orientation_histogram(img, w, h, p.c, p.r,
						round_half_even(kOriRadius * scl), kOriSigma * scl);
	const float threshold = top * kOriPeak;
	const float *hist = orient_hist_.data();
	std::vector<cv::KeyPoint> &kps = *out_;
	for (int j = 0; j < kOriBins; ++j) {
		const int l = j > 0 ? j - 1 : kOriBins - 1, r = j < kOriBins - 1 ? j + 1 : 0;
		if (!(hist[j] > hist[l] && hist[j] > hist[r] && hist[j] >= threshold))
			continue;
		float bin =
			float(j) + 0.5f * (hist[l] - hist[r]) / (hist[l] - 2 * hist[j] + hist[r]);
		bin = bin < 0 ? kOriBins + bin : bin >= kOriBins ? bin - kOriBins : bin;
		float angle = 360.f - (360.f / kOriBins) * bin;
		if (std::fabs(angle - 360.f) < FLT_EPSILON)
			angle = 0.f;

		cv::KeyPoint kp;
		kp.pt = pt2 * 0.5f;
		kp.size = size2 * 0.5f;
		kp.angle = angle;
		kp.response = std::fabs(p.contrast);
		kp.octave = (packed & ~255) | ((packed - 1) & 255);
		int slot;
		if (int(kps.size()) < capacity_) {
			slot = int(kps.size());
			kp.class_id = slot;
			kps.push_back(kp);
		} else {
			++dropped_;
			if (weakest_ < 0) {
				weakest_ = 0;
				for (int k = 1; k < capacity_; ++k)
					if (kps[size_t(k)].response <
					    kps[size_t(weakest_)].response)
						weakest_ = k;
			}
			if (!(kp.response > kps[size_t(weakest_)].response))
				continue;
			slot = weakest_;
			kp.class_id = slot;
			kps[size_t(slot)] = kp;
			weakest_ = 0;
			for (int k = 1; k < capacity_; ++k)
				if (kps[size_t(k)].response < kps[size_t(weakest_)].response)
					weakest_ = k;
		}
		// cv::SIFT's descriptor reads the keypoint back from its reported form.
		const float back = 2.f / float(1 << o); // octave o is 2^(o-1) input pixels
		float desc_angle = 360.f - kp.angle;
		if (std::fabs(desc_angle - 360.f) < FLT_EPSILON)
			desc_angle = 0.f;
		descriptor(img, w, h, kp.pt * back, desc_angle, kp.size * back * 0.5f,
			   descriptors_.ptr<float>(slot));
	}
}

// max_features, then cv::SIFT's order; the descriptor rows follow their keypoints (class_id
// holds each keypoint's row until here).
void Sift::finish(std::vector<cv::KeyPoint> &kps)
{
	const size_t all = kps.size();
	size_t kept = all;
	if (params_.max_features > 0 && all > size_t(params_.max_features)) {
		const size_t m = size_t(params_.max_features);
		auto stronger = [](const cv::KeyPoint &a, const cv::KeyPoint &b) {
			return a.response > b.response;
		};
		std::nth_element(kps.begin(), kps.begin() + std::ptrdiff_t(m) - 1, kps.end(),
				 stronger);
		const float edge = kps[m - 1].response;
		kept = size_t(std::partition(kps.begin() + std::ptrdiff_t(m), kps.end(),
					     [edge](const cv::KeyPoint &k) {
						     return k.response >= edge;
					     }) -
			      kps.begin());
	}
	std::sort(kps.begin(), kps.begin() + std::ptrdiff_t(kept), opencv_order);
	// Row i takes row kps[i].class_id: follow each cycle of the permutation once.
	std::fill(visited_.begin(), visited_.begin() + std::ptrdiff_t(all), std::uint8_t(0));
	for (size_t start = 0; start < all; ++start) {
		if (visited_[start])
			continue;
		std::memcpy(row_tmp_.data(), descriptors_.ptr<float>(int(start)),
			    sizeof(float) * kDescLength);
		size_t i = start;
		for (;;) {
			visited_[i] = 1;
			const size_t from = size_t(kps[i].class_id);
			if (from == start) {
				std::memcpy(descriptors_.ptr<float>(int(i)), row_tmp_.data(),
					    sizeof(float) * kDescLength);
				break;
			}
			std::memcpy(descriptors_.ptr<float>(int(i)),
				    descriptors_.ptr<float>(int(from)),
				    sizeof(float) * kDescLength);
			i = from;
		}
	}
	kps.resize(kept);
	for (cv::KeyPoint &k : kps)
		k.class_id = -1;
}

} // namespace handtrack
