// Stage: local binary patterns over a greyscale image (ALGORITHM.md section 2,
// thesis sections 4.1.1 and 5.2).
// Input: CV_8UC1 image of any size (1x1 included). Output: CV_8UC1 codes of the
// same size. Neighbours outside the image take the nearest edge pixel (border
// replication), so every pixel, borders included, has a code.
// State: none. Cost: one pass over the image; the SIMD kernels process 16 (SSE,
// NEON) or 32 (AVX2) pixels per step, borders included (each row is copied
// once into a small padded buffer).
// Errors: a non-CV_8UC1 input, or asking lbp() for an ISA that is not
// available, is a programming error and throws std::invalid_argument. codes
// may share memory with grey (in place); the codes are then computed aside.
//
// Neighbour p (p = 0..7) lies at angle 2*pi*p/8, counter-clockwise from +x
// with y pointing up: p = 0 is (x+1, y), p = 2 is (x, y-1) in image rows; the
// code has bit p set when neighbour p is >= the centre.
//
// Variants:
// - Original (OLBP, P=8, R=1): the 3x3 operator; bit p is set when neighbour p
//   is >= the centre (s(x) = 1 if x >= 0, thesis eq. 4.1).
// - Extended (ELBP, P=8, R=2): neighbours on a circle of radius 2 at angles
//   2*pi*p/8, sampled by bilinear interpolation in fixed point (see lbp.cpp for
//   the exact arithmetic, which the SIMD kernels reproduce bit for bit).
// - Uniform (ULBP): ELBP codes mapped through the 59-label uniform table (58
//   patterns with at most two 0/1 transitions, in increasing code order, get
//   labels 0..57; every other code gets 58).
#pragma once

#include <opencv2/core.hpp>

#include <array>
#include <cstdint>
#include <string_view>

namespace handtrack
{

enum class LbpVariant { Original, Extended, Uniform };

// "olbp", "elbp", "ulbp".
std::string_view to_string(LbpVariant v);
bool parse_lbp_variant(std::string_view name, LbpVariant &out);

// The instruction sets a kernel can run on.
enum class Isa { Scalar, Sse2, Avx2, Neon };
std::string_view to_string(Isa isa);
// True when this build has the kernel and this CPU can run it.
bool isa_available(Isa isa);
// The fastest available ISA; what lbp() uses.
Isa best_isa();

// The 256-entry uniform table: code -> label 0..58.
const std::array<std::uint8_t, 256> &uniform_lbp_table();

// The plain scalar reference: the test oracle for every SIMD kernel.
void lbp_reference(const cv::Mat &grey, LbpVariant v, cv::Mat &codes);
// The same codes on a chosen ISA (must be available). codes is (re)allocated
// only when its size or type differs, so a caller's buffer is reused.
void lbp(const cv::Mat &grey, LbpVariant v, cv::Mat &codes, Isa isa);
// The same codes on best_isa().
void lbp(const cv::Mat &grey, LbpVariant v, cv::Mat &codes);

} // namespace handtrack
