// What the Gaussian mixture's row kernels (src/simd/mixture_kernel.hpp) and their caller
// (src/gaussian_mixture.cpp) share: the model's layout and one row's arguments, as plain
// data, so that the ISA-compiled files use no inline function of OpenCV's core.
#pragma once

#include <cstdint>

namespace handtrack::simd
{

// The model is stored in groups of kMixtureGroup pixels along a row (the last group of a
// row partly used): per group, per mode, kMixtureFields rows of kMixtureGroup floats,
// weight, variance, then the B, G and R means. A vector of up to kMixtureGroup lanes then
// loads one field of one mode for neighbouring pixels in one instruction; 8 is AVX2's
// float width, SSE2 and NEON take a group in two halves.
constexpr int kMixtureGroup = 8;
constexpr int kMixtureFields = 5;
enum MixtureField { kWeight, kVariance, kMeanB, kMeanG, kMeanR };

struct MixtureRow {
	const float *bgr;         // cols interleaved B, G, R, as floats
	float *model;             // the row's groups
	std::uint8_t *used;       // modes in use, a byte per pixel (the groups' width)
	std::uint8_t *mask;       // the output row
	int cols;                 // the kernels do the whole groups, the caller the rest
	int mixtures;             // modes per pixel at most
	float alpha, keep, prune; // keep = 1 - alpha, prune = -alpha cT
	float tb, tg, ratio, var_init, var_min, var_max, tau;
	bool shadows;
	std::uint8_t shadow_value;
};

} // namespace handtrack::simd
