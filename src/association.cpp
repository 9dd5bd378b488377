#include "handtrack/association.hpp"

#include <limits>

namespace handtrack
{

void associate(const cv::Mat &labels, const std::vector<Cluster> &clusters,
	       const std::array<std::optional<Ellipse>, 2> &hypotheses, Association &out)
{
	const size_t k = clusters.size();
	out.cluster = {-1, -1};
	out.assigned = {};
	out.inside = {0, 0};
	out.supported.assign(k, 0);
	for (auto &s : out.shared)
		s.assign(k, 0);
	for (auto &m : out.moments)
		m.assign(k, {});
	if (!hypotheses[0] && !hypotheses[1])
		return;

	std::optional<EllipseDistance> dist[2];
	for (int h = 0; h < 2; ++h)
		if (hypotheses[h])
			dist[h].emplace(*hypotheses[h]);

	// Per hypothesis and cluster: pixels inside its ellipse (rule 1), and
	// pixels outside every ellipse for which it is the nearest (rule 2, which
	// applies only if the cluster turns out to be supported).
	std::array<std::vector<PixelMoments>, 2> &in = out.inside_moments;
	std::array<std::vector<PixelMoments>, 2> &nearest = out.moments;
	for (int h = 0; h < 2; ++h)
		in[h].assign(k, {});
	for (size_t ci = 0; ci < k; ++ci) {
		const Cluster &c = clusters[ci];
		for (int y = c.box.y; y < c.box.y + c.box.height; ++y) {
			const int *l = labels.ptr<int>(y);
			for (int x = c.box.x; x < c.box.x + c.box.width; ++x) {
				if (l[x] != c.label)
					continue;
				double d2[2] = {std::numeric_limits<double>::infinity(),
						std::numeric_limits<double>::infinity()};
				bool any_inside = false;
				for (int h = 0; h < 2; ++h) {
					if (!dist[h])
						continue;
					d2[h] = dist[h]->squared(x, y);
					if (d2[h] < 1.0) {
						in[h][ci].add(x, y);
						any_inside = true;
					}
				}
				if (!any_inside)
					nearest[d2[1] < d2[0] ? 1 : 0][ci].add(x, y);
			}
		}
	}

	for (size_t ci = 0; ci < k; ++ci)
		out.supported[ci] = in[0][ci].n > 0 || in[1][ci].n > 0;
	for (int h = 0; h < 2; ++h) {
		if (!dist[h])
			continue;
		int best = -1, best_n = 0;
		for (size_t ci = 0; ci < k; ++ci) {
			out.inside[h] += int(in[h][ci].n);
			// From here moments[h][ci] holds both rules' pixels, or none.
			if (!out.supported[ci]) {
				out.moments[h][ci] = {};
				continue;
			}
			out.moments[h][ci].add(in[h][ci]);
			const int n = int(out.moments[h][ci].n);
			out.shared[h][ci] = n;
			// Rule 3: the cluster sharing the most pixels; ties go to the first.
			if (n > best_n) {
				best_n = n;
				best = int(ci);
			}
		}
		out.cluster[h] = best;
		if (best >= 0)
			out.assigned[h] = out.moments[h][best];
	}
}

void Association::take(int h, int c)
{
	cluster[size_t(h)] = c;
	assigned[size_t(h)] = moments[size_t(h)][size_t(c)];
}

void Association::sharing(int h, std::vector<int> &out) const
{
	out.clear();
	for (size_t ci = 0; ci < shared[size_t(h)].size(); ++ci)
		if (shared[size_t(h)][ci] > 0)
			out.push_back(int(ci));
}

void unclaimed_clusters(const Association &a, std::vector<int> &out)
{
	out.clear();
	for (size_t ci = 0; ci < a.supported.size(); ++ci)
		if (!a.supported[ci] && int(ci) != a.cluster[0] && int(ci) != a.cluster[1])
			out.push_back(int(ci));
}

} // namespace handtrack
