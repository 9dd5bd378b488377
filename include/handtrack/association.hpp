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
	// moments[h][c]: the moments of those pixels (rules 1 and 2), so another
	// stage may choose a different cluster for a hypothesis (take()).
	std::array<std::vector<PixelMoments>, 2> moments;

	// Hypothesis h takes cluster c instead of rule 3's choice: the learning
	// phase's vote. c must share pixels with h.
	void take(int h, int c);
	// The clusters sharing pixels with hypothesis h.
	void sharing(int h, std::vector<int> &out) const;

	// Scratch of associate(), kept so that the steady state allocates nothing.
	std::array<std::vector<PixelMoments>, 2> inside_moments;
};

// The clusters that support no hypothesis and that no hypothesis took: the
// candidates the thesis' rule starts a missing hand from.
void unclaimed_clusters(const Association &a, std::vector<int> &out);

// hypotheses[h] empty = that hand has no hypothesis this frame.
void associate(const cv::Mat &labels, const std::vector<Cluster> &clusters,
	       const std::array<std::optional<Ellipse>, 2> &hypotheses, Association &out);

} // namespace handtrack
