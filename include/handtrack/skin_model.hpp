// Stage 2: dynamic skin model. Input: HSV frame and a face box.
// Output: a 0..255 skin probability map and the thresholded skin mask.
// State: the hue x saturation histogram learnt from the face.
#pragma once

#include "handtrack/config.hpp"
#include "handtrack/lbp.hpp" // Isa

#include <opencv2/core.hpp>

#include <cstdint>
#include <span>
#include <vector>

namespace handtrack
{

class SkinModel
{
public:
	// kernels: Fast smooths, normalises and mixes the histograms in its own loops over
	// buffers made here, touching no heap per frame; Reference through cv::GaussianBlur and
	// matrix expressions. The two agree to float rounding (tests/skin_model_test.cpp).
	explicit SkinModel(const SkinConfig &config, Kernels kernels = Kernels::Reference);

	// Samples the disc around the nose (centre of the face box, radius
	// sample_radius_fraction x width) and rebuilds the histogram.
	// Returns false if the disc holds no usable pixel.
	bool learn(const cv::Mat &hsv, const cv::Rect &face);
	// Default preset: the colour histogram of the whole frame, the
	// denominator of the Bayes ratio (background_ratio).
	void observe_frame(const cv::Mat &hsv);
	bool ready() const { return ready_; }
	void reset() { ready_ = false; }

	// prob: CV_8U back-projection; mask: 255 where prob > threshold (the
	// semantics of cv::threshold, as a plain OpenCV build would have them).
	void segment(const cv::Mat &hsv, cv::Mat &prob, cv::Mat &mask) const;

	// The fast kernels' path to the same model, bit for bit: from the frame's
	// colour bins and their counts (colour_bins.hpp) instead of its HSV image.
	bool learn_bins(const cv::Mat &bins, const cv::Rect &face);
	void observe_counts(std::span<const std::int32_t> counts);
	// isa: the back-projection's (AVX2 gathers from the bins' table, the others read the
	// table of every 16-bit value); the same pixels on each.
	void segment_bins(const cv::Mat &bins, cv::Mat &prob, cv::Mat &mask,
			  Isa isa = best_isa()) const;

	// The normalised histogram (CV_32F, hue_bins x sat_bins, max 255).
	const cv::Mat &histogram() const { return hist_; }
	// The sampling disc the last learn() used (for tests and the overlay).
	static void sample_disc(const cv::Rect &face, double radius_fraction, cv::Point &centre,
				int &radius);

private:
	void accumulate(const cv::Mat &hsv, const cv::Mat &mask, cv::Mat &hist) const;
	bool disc_mask(cv::Size frame, const cv::Rect &face);
	bool learn_histogram(cv::Mat &hist);
	void observe_histogram(cv::Mat &hist);
	void blur_and_threshold(cv::Mat &prob, cv::Mat &mask) const;
	void blur_histogram(cv::Mat &hist);
	void normalise_sum(cv::Mat &hist) const;
	void rebuild_in_place();
	cv::Mat disc_, sample_; // scratch: the sampling disc, a histogram being built
	cv::Rect disc_box_;     // a square of disc_ holding every pixel of the disc
	// Fast kernels' scratch: the hue-wrapped histogram, its row-filtered copy, the ratio.
	cv::Mat padded_, filtered_, ratio_;
	std::vector<float> gaussian_; // the kernel cv::GaussianBlur would use for the sigma
	std::vector<float> wide_row_; // a padded row with its border replicated, for the blur
	int pad_ = 0;

	SkinConfig config_;
	Kernels kernels_;
	cv::Mat hist_;       // P(colour | skin) x 255 / max, as used for back-projection
	cv::Mat face_hist_;  // normalised to sum 1
	cv::Mat frame_hist_; // normalised to sum 1
	cv::Mat lut_;        // hue_bins x sat_bins, CV_8U: the final probability per bin
	// lut_ for every 16-bit value a bin may hold (0 past its entries, kGatedBin's among
	// them), so that the back-projection looks each bin up without a bound check.
	std::vector<std::uint8_t> every_bin_;
	void copy_table(); // lut_ into every_bin_, after each rebuild
	bool have_frame_ = false;
	void rebuild();
	bool ready_ = false;
};

} // namespace handtrack
