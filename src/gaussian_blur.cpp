#include "handtrack/gaussian_blur.hpp"

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstring>

namespace handtrack
{

namespace
{

constexpr int kMaxRadius = ExactGaussianBlur::kMaxTaps / 2;

bool valid_side(int n)
{
	return n >= 1 && n <= ExactGaussianBlur::kMaxTaps && n % 2 == 1;
}

} // namespace

ExactGaussianBlur::ExactGaussianBlur(cv::Size max_src)
{
	reserve(max_src);
}

void ExactGaussianBlur::reserve(cv::Size max_src)
{
	const int width = std::max(max_src_.width, max_src.width);
	const int height = std::max(max_src_.height, max_src.height);
	if (width == max_src_.width && height == max_src_.height)
		return;
	max_src_ = cv::Size(width, height);
	const std::size_t area = std::size_t(width) * std::size_t(height);
	padded_.resize(std::size_t(width) + 2 * kMaxRadius);
	rows_.resize(area);
	sums_.resize(std::size_t(width));
	out_.resize(area);
}

bool ExactGaussianBlur::kernel(int n, double sigma, double *out)
{
	if (!valid_side(n))
		return false;
	if (n == 1) {
		out[0] = 1.0;
		return true;
	}
	if (!(sigma > 0.0))
		return false;
	// OpenCV computes these in software doubles (cv::softdouble), each +, * and / rounded as
	// IEEE rounds it, which the hardware's doubles match one for one; so the operations and
	// their order are kept: the scale -1/8 / sigma^2 applied to the squared doubled offset,
	// the sum of the left half doubled then plus the centre's 1, and the products by 1 / sum.
	// No product here is added to anything before rounding, so a compiler's contraction into
	// fused multiply-adds cannot change a bit. Only exp differs: OpenCV's own is a few ulps
	// off std::exp's (see fixed_kernel in the header for why the taps do not feel it).
	const int half = n / 2;
	const double scale = -0.125 / (sigma * sigma);
	double sum = 0.0;
	for (int i = 0, x = 1 - n; i < half; ++i, x += 2) {
		out[i] = std::exp(double(x * x) * scale);
		sum += out[i];
	}
	sum *= 2.0;
	sum += 1.0;
	const double norm = 1.0 / sum;
	for (int i = 0; i < half; ++i) {
		out[i] *= norm;
		out[n - 1 - i] = out[i];
	}
	out[half] = norm;
	return true;
}

bool ExactGaussianBlur::fixed_kernel(int n, double sigma, std::uint16_t *taps)
{
	double k[kMaxTaps];
	if (!kernel(n, sigma, k))
		return false;
	// Error diffusion from the outer taps in, each rounded with what the last one lost
	// carried over (half to even, as OpenCV's cvRound of a softdouble), and the centre made
	// whatever brings the sum to exactly 256: a constant image stays constant.
	const int half = n / 2;
	double carry = 0.0;
	int sum = 0;
	for (int i = 0; i < half; ++i) {
		const double wanted = k[i] * 256.0 + carry;
		const double rounded = std::nearbyint(wanted);
		carry = wanted - rounded;
		const int tap = int(rounded);
		taps[i] = taps[n - 1 - i] = std::uint16_t(tap);
		sum += tap;
	}
	taps[half] = std::uint16_t(256 - 2 * sum);
	return true;
}

const ExactGaussianBlur::Taps &ExactGaussianBlur::taps(Taps &cache, int n, double sigma)
{
	if (cache.n != n || cache.sigma != sigma) {
		fixed_kernel(n, sigma, cache.v);
		cache.n = n;
		cache.sigma = sigma;
	}
	return cache;
}

bool ExactGaussianBlur::blur(const cv::Mat &src, cv::Mat &dst, cv::Size ksize, double sigma_x,
			     double sigma_y)
{
	if (src.empty() || src.dims != 2 || src.type() != CV_8UC1)
		return false;
	if (!valid_side(ksize.width) || !valid_side(ksize.height))
		return false;
	// OpenCV's own adjustments, in its order: a side of one pixel is not filtered along (with
	// a replicated border the result would be the same), a missing sigma_y is sigma_x, and
	// sigmas within DBL_EPSILON of each other share the first one's kernel.
	if (src.cols == 1)
		ksize.width = 1;
	if (src.rows == 1)
		ksize.height = 1;
	if (sigma_y <= 0.0)
		sigma_y = sigma_x;
	if (ksize.width == ksize.height && std::abs(sigma_x - sigma_y) < DBL_EPSILON)
		sigma_y = sigma_x;
	if ((ksize.width > 1 && !(sigma_x > 0.0)) || (ksize.height > 1 && !(sigma_y > 0.0)))
		return false;

	reserve(src.size());
	const int width = src.cols, height = src.rows;
	const Taps &kx = taps(x_, ksize.width, sigma_x);
	const Taps &ky = taps(y_, ksize.height, sigma_y);

	// Rows: each output at most 255 * 256, so 16 bits hold it exactly, and every partial sum
	// too (no term is negative); OpenCV's row pass loses nothing either. Tap by tap across
	// the row rather than pixel by pixel: the compiler's vectors take 16-bit lanes then.
	const int rx = kx.n / 2;
	std::uint8_t *padded = padded_.data();
	for (int y = 0; y < height; ++y) {
		const std::uint8_t *in = src.ptr<std::uint8_t>(y);
		std::uint16_t *row = rows_.data() + std::size_t(y) * width;
		if (rx == 0) {
			for (int x = 0; x < width; ++x)
				row[x] = std::uint16_t(in[x] << 8);
			continue;
		}
		// Replicated past each end as often as the radius needs, however narrow the row.
		std::memset(padded, in[0], rx);
		std::memcpy(padded + rx, in, width);
		std::memset(padded + rx + width, in[width - 1], rx);
		const int centre = kx.v[rx];
		for (int x = 0; x < width; ++x)
			row[x] = std::uint16_t(centre * padded[x + rx]);
		for (int i = 0; i < rx; ++i) {
			const int tap = kx.v[i];
			if (tap == 0)
				continue;
			const std::uint8_t *left = padded + i, *right = padded + 2 * rx - i;
			for (int x = 0; x < width; ++x)
				row[x] = std::uint16_t(row[x] + tap * (left[x] + right[x]));
		}
	}

	// Columns: at most 255 * 256 * 256 before rounding, well inside 32 bits. A tap pairs
	// rows above and below, clamped to the image (the replicated border).
	const int ry = ky.n / 2;
	std::uint32_t *sums = sums_.data();
	const std::uint16_t *rows = rows_.data();
	auto row_at = [&](int y) {
		return rows + std::size_t(std::clamp(y, 0, height - 1)) * width;
	};
	for (int y = 0; y < height; ++y) {
		const std::uint16_t *c = row_at(y);
		const std::uint32_t centre = ky.v[ry];
		for (int x = 0; x < width; ++x)
			sums[x] = centre * c[x];
		for (int j = 0; j < ry; ++j) {
			const std::uint32_t tap = ky.v[j];
			if (tap == 0)
				continue;
			const std::uint16_t *above = row_at(y - ry + j);
			const std::uint16_t *below = row_at(y + ry - j);
			for (int x = 0; x < width; ++x)
				sums[x] += tap * (std::uint32_t(above[x]) + below[x]);
		}
		// Half up, as OpenCV's fixed-point conversion rounds; 255 at most already, but the
		// clamp keeps that from resting on the argument.
		std::uint8_t *out = out_.data() + std::size_t(y) * width;
		for (int x = 0; x < width; ++x)
			out[x] =
				std::uint8_t(std::min<std::uint32_t>(255, (sums[x] + 32768) >> 16));
	}
	dst = cv::Mat(height, width, CV_8UC1, out_.data());
	return true;
}

} // namespace handtrack
