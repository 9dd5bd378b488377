// Stage 6: association of skin pixels and clusters to the two hypotheses
// (ALGORITHM.md section 1, step 9; after Argyros & Lourakis 2004).
// Input: label image, clusters, the predicted ellipses. Output: for each
// hypothesis the cluster it takes and the moments of the pixels assigned to
// it there; for each cluster whether it supports any hypothesis.
// State: none.
#pragma once

#include "handtrack/clusters.hpp"

#include <array>
#include <optional>
#include <vector>

namespace handtrack
{

struct Association {
	// Per hypothesis: index into the cluster list, or -1.
	std::array<int, 2> cluster{-1, -1};
	// Pixels of the chosen cluster assigned to the hypothesis (rules 1 and 2).
	std::array<PixelMoments, 2> assigned;
	// Foreground-skin pixels inside each predicted ellipse, in any cluster
	// (the stationary-hand repair test).
	std::array<int, 2> inside{0, 0};
	// Per cluster: at least one pixel inside some ellipse.
	std::vector<char> supported;
	// shared[h][c]: pixels of cluster c assigned to hypothesis h.
	std::array<std::vector<int>, 2> shared;
};

// The clusters that support no hypothesis and that no hypothesis took: the
// candidates the thesis' rule starts a missing hand from.
void unclaimed_clusters(const Association &a, std::vector<int> &out);

// hypotheses[h] empty = that hand has no hypothesis this frame.
void associate(const cv::Mat &labels, const std::vector<Cluster> &clusters,
	       const std::array<std::optional<Ellipse>, 2> &hypotheses, Association &out);

} // namespace handtrack
