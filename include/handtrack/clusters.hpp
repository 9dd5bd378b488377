// Stage 5: connected components of the foreground-skin image, with the
// moments each ellipse needs. Input: binary mask. Output: label image and
// the clusters that survive the noise and size filters.
#pragma once

#include "handtrack/config.hpp"
#include "handtrack/ellipse.hpp"

#include <opencv2/core.hpp>

#include <vector>

namespace handtrack
{

struct Cluster {
	int label = 0; // value in the label image
	int area = 0;
	cv::Rect box;
	PixelMoments moments;
	Ellipse ellipse; // at the tracking ellipse scale
};

class ClusterFinder
{
public:
	explicit ClusterFinder(const ClusterConfig &config, double ellipse_scale);
	// min_area: the size filter for this frame (quarter face area, or the
	// frame fallback). Labels of dropped components are zeroed in labels.
	void find(const cv::Mat &mask, int min_area, cv::Mat &labels, std::vector<Cluster> &out);
	// The size filter ALGORITHM.md gives: a quarter of the face area.
	int min_area(const cv::Size &frame, const cv::Rect *face) const;

private:
	ClusterConfig config_;
	double ellipse_scale_;
	cv::Mat stats_, centroids_, cleaned_, kernel_open_, kernel_close_;
	std::vector<int> remap_;
};

} // namespace handtrack
