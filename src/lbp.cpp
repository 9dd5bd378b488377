#include "handtrack/lbp.hpp"

#include <algorithm>
#include <bit>
#include <cstddef>
#include <cstring>
#include <stdexcept>
#include <string>

#if defined(HANDTRACK_LBP_NEON) && !defined(__aarch64__)
#include <asm/hwcap.h>
#include <sys/auxv.h>
#endif

// Neighbour order, shared by every variant and by the SIMD kernels: p = 0 is
// to the right of the centre and p runs counter-clockwise with y pointing up,
// so the angle of neighbour p is 2*pi*p/8 and its image offset is
// (R cos(2 pi p/8), -R sin(2 pi p/8)) (image rows grow downwards):
//
//	OLBP (R = 1)		ELBP (R = 2; d = diagonal sample, see below)
//	3 2 1			. d3 2 d1 .
//	4 c 0			4  .  c  . 0
//	5 6 7			. d5 6 d7 .
//
// Bit p of the code is s(g_p - g_c), s(x) = 1 if x >= 0 (thesis eq. 4.1).
//
// ELBP diagonals (p odd) sit at (+-sqrt2, -+sqrt2), between the integer
// offsets 1 and 2 on each axis, at fraction f = sqrt2 - 1 = 0.41421 from the
// inner pixel. Bilinear interpolation in floating point would make the codes
// depend on rounding and on the instruction set, so the weights of the 2x2
// cell are quantised once, to integers summing to exactly 256:
//
//	inner/inner  (1-f)^2  = 0.34315 * 256 = 87.845 -> 88
//	inner/outer  (1-f) f  = 0.24264 * 256 = 62.117 -> 62   (two pixels)
//	outer/outer  f^2      = 0.17157 * 256 = 43.922 -> 44
//	                                     sum: 88 + 62 + 62 + 44 = 256
//
// For diagonal direction (dx, dy) in {-1, 1}^2 the sample is
//	S = 88 g(x+dx, y+dy) + 62 g(x+2dx, y+dy) + 62 g(x+dx, y+2dy) + 44 g(x+2dx, y+2dy)
// and the bit is set when S >= 256 g_c: exact integer arithmetic with no
// rounding and no division. S <= 255 * 256 = 65280, so it fits a 16-bit lane,
// and because 256 g_c is a multiple of 256 the test is equivalent to
// (S >> 8) >= g_c, which lets the kernels compare in 8-bit lanes.
//
// Borders: a neighbour outside the image takes the nearest edge pixel
// (coordinates clamped independently per axis), for the four pixels of a
// diagonal cell too.

namespace handtrack
{

// The SIMD kernels (src/simd/lbp_*.cpp, one generic source compiled per ISA)
// compute one row of codes, columns [0, cols) with cols >= kKernelMinCols,
// from 2r + 1 row pointers (r = 1 for OLBP, 2 otherwise), each readable over
// [-r, cols + r). They take raw rows rather than cv::Mat so that the
// ISA-compiled files call no inline function of OpenCV's core, whose
// out-of-line copies the linker could share with baseline code (see
// lbp_avx2.cpp); variant is static_cast<int>(LbpVariant).
namespace simd
{
#if defined(HANDTRACK_LBP_SSE2)
void lbp_row_sse2(const std::uint8_t *const *rows, std::uint8_t *out, int cols, int variant);
#endif
#if defined(HANDTRACK_LBP_AVX2)
void lbp_row_avx2(const std::uint8_t *const *rows, std::uint8_t *out, int cols, int variant);
#endif
#if defined(HANDTRACK_LBP_NEON)
void lbp_row_neon(const std::uint8_t *const *rows, std::uint8_t *out, int cols, int variant);
#endif
} // namespace simd

namespace
{

constexpr int kInnerInner = 88;
constexpr int kInnerOuter = 62;
constexpr int kOuterOuter = 44;
static_assert(kInnerInner + 2 * kInnerOuter + kOuterOuter == 256);

// Offsets of the OLBP neighbours and of the ELBP axis points (p even) and
// diagonal directions (p odd), in the order documented above.
constexpr int kRingDx[8] = {1, 1, 0, -1, -1, -1, 0, 1};
constexpr int kRingDy[8] = {0, -1, -1, -1, 0, 1, 1, 1};

int radius_of(LbpVariant v)
{
	return v == LbpVariant::Original ? 1 : 2;
}

class Clamped
{
public:
	explicit Clamped(const cv::Mat &grey) : grey_(grey) {}
	int operator()(int x, int y) const
	{
		x = std::clamp(x, 0, grey_.cols - 1);
		y = std::clamp(y, 0, grey_.rows - 1);
		return grey_.ptr<std::uint8_t>(y)[x];
	}

private:
	const cv::Mat &grey_;
};

std::uint8_t olbp_at(const Clamped &g, int x, int y)
{
	const int centre = g(x, y);
	int code = 0;
	for (int p = 0; p < 8; ++p)
		if (g(x + kRingDx[p], y + kRingDy[p]) >= centre)
			code |= 1 << p;
	return static_cast<std::uint8_t>(code);
}

std::uint8_t elbp_at(const Clamped &g, int x, int y)
{
	const int centre = g(x, y);
	int code = 0;
	for (int p = 0; p < 8; ++p) {
		const int dx = kRingDx[p], dy = kRingDy[p];
		bool set;
		if (p % 2 == 0) {
			set = g(x + 2 * dx, y + 2 * dy) >= centre;
		} else {
			const int s = kInnerInner * g(x + dx, y + dy) +
				      kInnerOuter * g(x + 2 * dx, y + dy) +
				      kInnerOuter * g(x + dx, y + 2 * dy) +
				      kOuterOuter * g(x + 2 * dx, y + 2 * dy);
			set = s >= 256 * centre;
		}
		if (set)
			code |= 1 << p;
	}
	return static_cast<std::uint8_t>(code);
}

std::uint8_t code_at(const Clamped &g, LbpVariant v, int x, int y)
{
	switch (v) {
	case LbpVariant::Original:
		return olbp_at(g, x, y);
	case LbpVariant::Extended:
		return elbp_at(g, x, y);
	case LbpVariant::Uniform:
		return uniform_lbp_table()[elbp_at(g, x, y)];
	}
	return 0;
}

void scalar_lbp(const cv::Mat &grey, LbpVariant v, cv::Mat &codes)
{
	const Clamped g(grey);
	for (int y = 0; y < grey.rows; ++y) {
		std::uint8_t *out = codes.ptr<std::uint8_t>(y);
		for (int x = 0; x < grey.cols; ++x)
			out[x] = code_at(g, v, x, y);
	}
}

void check_input(const cv::Mat &grey)
{
	if (grey.type() != CV_8UC1)
		throw std::invalid_argument("lbp: input must be CV_8UC1, got type " +
					    std::to_string(grey.type()));
}

// True when writing codes would overwrite pixels still to be read.
bool overlaps(const cv::Mat &a, const cv::Mat &b)
{
	return a.datastart < b.dataend && b.datastart < a.dataend;
}

// The kernels' numbering of the variants (src/simd/lbp_kernel.hpp).
static_assert(static_cast<int>(LbpVariant::Original) == 0 &&
	      static_cast<int>(LbpVariant::Extended) == 1 &&
	      static_cast<int>(LbpVariant::Uniform) == 2);

// kMinCols of src/simd/lbp_kernel.hpp.
constexpr int kKernelMinCols = 64;

void run_row_kernel([[maybe_unused]] const std::uint8_t *const *rows,
		    [[maybe_unused]] std::uint8_t *out, [[maybe_unused]] int cols, LbpVariant v,
		    Isa isa)
{
	[[maybe_unused]] const int variant = static_cast<int>(v);
	switch (isa) {
#if defined(HANDTRACK_LBP_SSE2)
	case Isa::Sse2:
		simd::lbp_row_sse2(rows, out, cols, variant);
		return;
#endif
#if defined(HANDTRACK_LBP_AVX2)
	case Isa::Avx2:
		simd::lbp_row_avx2(rows, out, cols, variant);
		return;
#endif
#if defined(HANDTRACK_LBP_NEON)
	case Isa::Neon:
		simd::lbp_row_neon(rows, out, cols, variant);
		return;
#endif
	default:
		throw std::logic_error("lbp: no kernel for " + std::string(to_string(isa)));
	}
}

// The kernels see the image through a ring of 2r + 1 padded copies of its
// rows: each row is copied once, with r replicated pixels on the left and
// replicated pixels on the right up to the kernel's width, so borders,
// narrow images and ROIs need no special case and every code is computed by
// the kernel. Rows above and below the image are the edge rows' copies.
// Images narrower than the kernels' minimum are computed at that width into
// a scratch row and cut back.
void simd_lbp(const cv::Mat &grey, LbpVariant v, cv::Mat &codes, Isa isa)
{
	const int r = radius_of(v);
	const int rows = grey.rows, cols = grey.cols;
	const int width = std::max(cols, kKernelMinCols);
	const int window = 2 * r + 1;
	const std::size_t stride = static_cast<std::size_t>(width + 2 * r);
	// One buffer for the ring and the scratch row, on the stack up to a
	// 640-pixel-wide ELBP frame: hand patches are small and many.
	cv::AutoBuffer<std::uint8_t, 4096> buffer(static_cast<std::size_t>(window) * stride +
						  static_cast<std::size_t>(width));
	std::uint8_t *const ring = buffer.data();
	std::uint8_t *const narrow = ring + static_cast<std::size_t>(window) * stride;

	// Row y goes to slot y % window: the rows one output row needs are at
	// most window consecutive ones, so they never share a slot.
	auto slot = [&](int y) { return ring + static_cast<std::size_t>(y % window) * stride; };
	int padded = 0; // rows [0, padded) have been copied
	const std::uint8_t *around[5];
	for (int y = 0; y < rows; ++y) {
		for (; padded <= std::min(rows - 1, y + r); ++padded) {
			const std::uint8_t *src = grey.ptr<std::uint8_t>(padded);
			std::uint8_t *dst = slot(padded);
			std::memset(dst, src[0], r);
			std::memcpy(dst + r, src, cols);
			std::memset(dst + r + cols, src[cols - 1], stride - r - cols);
		}
		for (int dy = -r; dy <= r; ++dy)
			around[dy + r] = slot(std::clamp(y + dy, 0, rows - 1)) + r;
		if (cols < width) {
			run_row_kernel(around, narrow, width, v, isa);
			std::memcpy(codes.ptr<std::uint8_t>(y), narrow, cols);
		} else {
			run_row_kernel(around, codes.ptr<std::uint8_t>(y), width, v, isa);
		}
	}
}

// codes is already allocated, distinct from grey's memory.
void lbp_into(const cv::Mat &grey, LbpVariant v, cv::Mat &codes, Isa isa)
{
	if (isa == Isa::Scalar)
		scalar_lbp(grey, v, codes);
	else
		simd_lbp(grey, v, codes, isa);
}

} // namespace

std::string_view to_string(LbpVariant v)
{
	switch (v) {
	case LbpVariant::Original:
		return "olbp";
	case LbpVariant::Extended:
		return "elbp";
	case LbpVariant::Uniform:
		return "ulbp";
	}
	return "?";
}

bool parse_lbp_variant(std::string_view name, LbpVariant &out)
{
	for (LbpVariant v : {LbpVariant::Original, LbpVariant::Extended, LbpVariant::Uniform}) {
		if (name == to_string(v)) {
			out = v;
			return true;
		}
	}
	return false;
}

std::string_view to_string(Isa isa)
{
	switch (isa) {
	case Isa::Scalar:
		return "scalar";
	case Isa::Sse2:
		return "sse2";
	case Isa::Avx2:
		return "avx2";
	case Isa::Neon:
		return "neon";
	}
	return "?";
}

bool isa_available(Isa isa)
{
	switch (isa) {
	case Isa::Scalar:
		return true;
	case Isa::Sse2:
#if defined(HANDTRACK_LBP_SSE2)
		// SSE2 is part of x86-64 itself.
		return true;
#else
		return false;
#endif
	case Isa::Avx2:
#if defined(HANDTRACK_LBP_AVX2)
		return __builtin_cpu_supports("avx2");
#else
		return false;
#endif
	case Isa::Neon:
#if defined(HANDTRACK_LBP_NEON) && defined(__aarch64__)
		// NEON is part of AArch64 itself.
		return true;
#elif defined(HANDTRACK_LBP_NEON)
		// 32-bit arm: optional; Linux reports it in the auxiliary vector.
		return (getauxval(AT_HWCAP) & HWCAP_NEON) != 0;
#else
		return false;
#endif
	}
	return false;
}

Isa best_isa()
{
	static const Isa best = [] {
		for (Isa isa : {Isa::Avx2, Isa::Sse2, Isa::Neon})
			if (isa_available(isa))
				return isa;
		return Isa::Scalar;
	}();
	return best;
}

const std::array<std::uint8_t, 256> &uniform_lbp_table()
{
	static const std::array<std::uint8_t, 256> table = [] {
		std::array<std::uint8_t, 256> t{};
		std::uint8_t next = 0;
		for (int code = 0; code < 256; ++code) {
			const auto c = static_cast<std::uint8_t>(code);
			// Circular 0/1 transitions: the bits that differ from their
			// neighbour one step round the ring.
			const int transitions = std::popcount(static_cast<std::uint8_t>(
				c ^ static_cast<std::uint8_t>(std::rotl(c, 1))));
			t[code] = transitions <= 2 ? next++ : 58;
		}
		return t;
	}();
	return table;
}

void lbp_reference(const cv::Mat &grey, LbpVariant v, cv::Mat &codes)
{
	lbp(grey, v, codes, Isa::Scalar);
}

void lbp(const cv::Mat &grey, LbpVariant v, cv::Mat &codes, Isa isa)
{
	check_input(grey);
	if (!isa_available(isa))
		throw std::invalid_argument("lbp: instruction set '" + std::string(to_string(isa)) +
					    "' is not available on this build or CPU");
	if (grey.empty()) {
		codes.create(grey.size(), CV_8UC1);
		return;
	}
	if (codes.size() == grey.size() && codes.type() == CV_8UC1 && overlaps(codes, grey)) {
		// In place (or overlapping): every code reads its neighbours' pixels,
		// so compute aside and copy.
		cv::Mat fresh(grey.size(), CV_8UC1);
		lbp_into(grey, v, fresh, isa);
		fresh.copyTo(codes);
		return;
	}
	codes.create(grey.size(), CV_8UC1);
	lbp_into(grey, v, codes, isa);
}

void lbp(const cv::Mat &grey, LbpVariant v, cv::Mat &codes)
{
	lbp(grey, v, codes, best_isa());
}

} // namespace handtrack
