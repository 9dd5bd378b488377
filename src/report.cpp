// The evaluation report: report.md plus plots drawn with OpenCV alone, so the
// evaluation needs no plotting toolkit on the machines that run it.
//
// Image layout (fixed, so runs can be compared side by side and tests can rely on it):
//  - lambda.png: 900 x (110 + 30 * max(1, clips)) pixels. A horizontal bar chart, because
//    horizontal names stay readable at any length: clip names on the left, per clip a blue bar
//    (right hand) above a red bar (left hand), lambda on a 0..1 axis at the bottom, a dashed green
//    line at the 0.7 success threshold. A hand with no labelled frame gets no bar, only a grey
//    "no labels" note, so it cannot be mistaken for lambda 0.
//  - NAME_trajectory.png: 900 x 500 pixels. Title (clip name), legend row, then x over frame above
//    y over frame (both in image pixels, values increasing upwards). References are thick and
//    dark (right blue, left red), estimates thin and light in the same hue, and a light grey band
//    of +-radius around each reference shows where an estimate counts as correct. Frames
//    without a value leave a gap; an isolated value is drawn as a dot.
#include "handtrack/report.hpp"

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <locale>
#include <optional>
#include <set>
#include <sstream>
#include <system_error>

namespace handtrack
{
namespace
{

namespace fs = std::filesystem;

// Colours are BGR. Index 0 is the signer's right hand, 1 the left, as in ClipScore.
const cv::Scalar kWhite(255, 255, 255);
const cv::Scalar kText(30, 30, 30);
const cv::Scalar kMuted(140, 140, 140);
const cv::Scalar kAxis(80, 80, 80);
const cv::Scalar kGrid(232, 232, 232);
const cv::Scalar kBand(222, 222, 222);
const cv::Scalar kStripe(246, 246, 246);
const cv::Scalar kThreshold(0, 150, 0);
const cv::Scalar kRef[2] = {cv::Scalar(200, 70, 0), cv::Scalar(0, 0, 200)};
const cv::Scalar kEst[2] = {cv::Scalar(245, 165, 70), cv::Scalar(80, 100, 245)};
const cv::Scalar kBar[2] = {cv::Scalar(205, 110, 30), cv::Scalar(50, 50, 215)};
const char *const kHandName[2] = {"right", "left"};

constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
constexpr double kSuccessThreshold = 0.7;
// Sub-pixel drawing: plots with many frames per pixel column would otherwise look jagged.
constexpr int kShift = 4;
constexpr double kShiftScale = 1 << kShift;

bool fail(std::string *error, const std::string &message)
{
	if (error)
		*error = message;
	return false;
}

// The classic locale keeps "0.700" from turning into "0,700" under a user's locale.
std::string fixed(double v, int decimals)
{
	std::ostringstream s;
	s.imbue(std::locale::classic());
	s.setf(std::ios::fixed);
	s.precision(decimals);
	s << v;
	return s.str();
}

std::string quoted(const std::string &path)
{
	return "'" + path + "'";
}

// Recomputed here rather than calling ClipScore::mean_lambda() so the report links without
// evaluation.cpp; the rule is the one evaluation.hpp documents.
std::optional<double> clip_mean(const ClipScore &c)
{
	double sum = 0.0;
	int n = 0;
	for (const HandScore &h : c.hands) {
		if (h.evaluated > 0) {
			sum += h.lambda();
			++n;
		}
	}
	if (n == 0)
		return std::nullopt;
	return sum / n;
}

bool clip_success(const ClipScore &c)
{
	std::optional<double> m = clip_mean(c);
	return m && *m > kSuccessThreshold;
}

std::string hand_cell(const HandScore &h)
{
	if (h.evaluated <= 0)
		return "-";
	return fixed(h.lambda(), 3) + " (" + std::to_string(h.evaluated) + ")";
}

// File names must survive every file system and a Markdown link without escaping.
std::string sanitize(const std::string &name)
{
	std::string out;
	for (char ch : name) {
		bool keep = (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') ||
			    (ch >= '0' && ch <= '9') || ch == '_' || ch == '-';
		out += keep ? ch : '_';
	}
	return out.empty() ? "clip" : out;
}

std::string one_line(const std::string &s)
{
	std::string out = s;
	std::replace(out.begin(), out.end(), '\n', ' ');
	std::replace(out.begin(), out.end(), '\r', ' ');
	return out;
}

// A '|' inside a cell would split the table row.
std::string table_cell(const std::string &s)
{
	std::string out;
	for (char ch : one_line(s)) {
		if (ch == '|')
			out += '\\';
		out += ch;
	}
	return out;
}

std::string alt_text(const std::string &s)
{
	std::string out;
	for (char ch : one_line(s))
		if (ch != '[' && ch != ']')
			out += ch;
	return out;
}

cv::Point fx(cv::Point2d p)
{
	return {cvRound(p.x * kShiftScale), cvRound(p.y * kShiftScale)};
}

int text_width(const std::string &t, double scale, int thickness)
{
	int baseline = 0;
	return cv::getTextSize(t, kFont, scale, thickness, &baseline).width;
}

// Cuts from the middle: clip names tend to differ at their ends ("..._01", "..._02").
std::string fit_text(const std::string &t, double scale, int thickness, int max_width)
{
	if (text_width(t, scale, thickness) <= max_width)
		return t;
	for (size_t keep = t.size(); keep-- > 1;) {
		size_t tail = keep / 2;
		std::string s = t.substr(0, keep - tail) + ".." + t.substr(t.size() - tail);
		if (text_width(s, scale, thickness) <= max_width)
			return s;
	}
	return "..";
}

void put_text(cv::Mat &img, const std::string &t, cv::Point org, double scale,
	      const cv::Scalar &colour, int thickness = 1)
{
	cv::putText(img, t, org, kFont, scale, colour, thickness, cv::LINE_AA);
}

void put_text_right(cv::Mat &img, const std::string &t, cv::Point right_baseline, double scale,
		    const cv::Scalar &colour, int thickness = 1)
{
	put_text(img, t, {right_baseline.x - text_width(t, scale, thickness), right_baseline.y},
		 scale, colour, thickness);
}

void put_text_centred(cv::Mat &img, const std::string &t, cv::Point centre_baseline, double scale,
		      const cv::Scalar &colour, int thickness = 1)
{
	int x = centre_baseline.x - text_width(t, scale, thickness) / 2;
	put_text(img, t, {x, centre_baseline.y}, scale, colour, thickness);
}

void dashed_line(cv::Mat &img, cv::Point2d a, cv::Point2d b, const cv::Scalar &colour,
		 int thickness, double dash, double gap)
{
	double len = std::hypot(b.x - a.x, b.y - a.y);
	if (len <= 0.0)
		return;
	cv::Point2d d = (b - a) * (1.0 / len);
	for (double s = 0.0; s < len; s += dash + gap) {
		double e = std::min(len, s + dash);
		cv::line(img, fx(a + d * s), fx(a + d * e), colour, thickness, cv::LINE_AA, kShift);
	}
}

// Steps of 1, 2 or 5 times a power of ten read as round numbers.
double nice_step(double range, int target_ticks)
{
	if (!(range > 0.0) || !std::isfinite(range))
		return 1.0;
	double raw = range / target_ticks;
	double mag = std::pow(10.0, std::floor(std::log10(raw)));
	double f = raw / mag;
	double nice = f <= 1.0 ? 1.0 : f <= 2.0 ? 2.0 : f <= 5.0 ? 5.0 : 10.0;
	return nice * mag;
}

std::string tick_label(double v, double step)
{
	int decimals = step >= 1.0 ? 0 : std::min(6, int(std::ceil(-std::log10(step) - 1e-9)));
	if (std::abs(v) < step * 1e-6)
		v = 0.0; // no "-0"
	return fixed(v, decimals);
}

// ---------------------------------------------------------------------------------------------
// lambda.png

cv::Mat draw_lambda_chart(const std::vector<ClipScore> &clips)
{
	const int rows = std::max<int>(1, int(clips.size()));
	const int row_h = 30;
	const int width = 900;
	const int top = 60;
	const int bottom = top + rows * row_h;
	const int height = bottom + 50;
	const double name_scale = 0.45;

	int widest = 0;
	for (const ClipScore &c : clips)
		widest = std::max(widest, text_width(one_line(c.name), name_scale, 1));
	const int left = std::clamp(widest + 16, 90, 320);
	const int right = width - 60; // room for the value printed after a full bar
	auto x_at = [&](double v) { return left + std::clamp(v, 0.0, 1.0) * (right - left); };

	cv::Mat img(height, width, CV_8UC3, kWhite);
	put_text_centred(img, "Tracking ratio lambda per clip", {width / 2, 24}, 0.6, kText, 2);

	// Legend, centred on one row.
	const std::string legend_text[3] = {"right hand", "left hand", "success threshold 0.7"};
	int legend_w = 0;
	for (const std::string &t : legend_text)
		legend_w += 22 + text_width(t, 0.45, 1) + 20;
	int lx = (width - legend_w) / 2;
	for (int i = 0; i < 3; ++i) {
		if (i < 2)
			cv::rectangle(img, {lx, 38}, {lx + 16, 48}, kBar[i], cv::FILLED);
		else
			dashed_line(img, {double(lx), 43.0}, {lx + 16.0, 43.0}, kThreshold, 2, 4,
				    3);
		put_text(img, legend_text[i], {lx + 22, 48}, 0.45, kText);
		lx += 22 + text_width(legend_text[i], 0.45, 1) + 20;
	}

	for (int r = 0; r < rows; r += 2)
		cv::rectangle(img, {left, top + r * row_h}, {right, top + (r + 1) * row_h - 1},
			      kStripe, cv::FILLED);
	for (int t = 0; t <= 10; ++t) {
		int x = cvRound(x_at(t / 10.0));
		cv::line(img, {x, top}, {x, bottom}, kGrid, 1);
		cv::line(img, {x, bottom}, {x, bottom + 5}, kAxis, 1);
		put_text_centred(img, fixed(t / 10.0, 1), {x, bottom + 19}, 0.4, kText);
	}
	put_text_centred(img, "lambda (fraction of labelled frames within the radius)",
			 {(left + right) / 2, bottom + 40}, 0.42, kText);

	if (clips.empty())
		put_text(img, "no clips", {left + 8, top + 19}, 0.45, kMuted);
	// Labels are drawn after the threshold line, which would otherwise cross them.
	struct Label {
		std::string text;
		cv::Point org;
		cv::Scalar colour, background;
	};
	std::vector<Label> labels;
	for (size_t i = 0; i < clips.size(); ++i) {
		const ClipScore &c = clips[i];
		int y0 = top + int(i) * row_h;
		const cv::Scalar &row_bg = i % 2 == 0 ? kStripe : kWhite;
		put_text_right(img, fit_text(one_line(c.name), name_scale, 1, left - 16),
			       {left - 8, y0 + 19}, name_scale, kText);
		for (int h = 0; h < 2; ++h) {
			int by = y0 + 5 + h * 11;
			const HandScore &hs = c.hands[h];
			if (hs.evaluated <= 0) {
				labels.push_back({std::string(kHandName[h]) + ": no labels",
						  {left + 4, by + 8},
						  kMuted,
						  row_bg});
				continue;
			}
			double v = hs.lambda();
			int bx = cvRound(x_at(v));
			if (bx > left)
				cv::rectangle(img, {left, by}, {bx, by + 8}, kBar[h], cv::FILLED);
			labels.push_back({fixed(v, 3), {bx + 4, by + 8}, kText, row_bg});
		}
	}

	// Axes and threshold last so bars cannot hide them.
	cv::line(img, {left, top}, {left, bottom}, kAxis, 1);
	cv::line(img, {left, bottom}, {right, bottom}, kAxis, 1);
	double tx = x_at(kSuccessThreshold);
	dashed_line(img, {tx, double(top)}, {tx, double(bottom)}, kThreshold, 2, 6, 4);
	for (const Label &l : labels) {
		// A backing in the row colour keeps the digits legible where they sit on the line.
		int baseline = 0;
		cv::Size sz = cv::getTextSize(l.text, kFont, 0.33, 1, &baseline);
		cv::rectangle(img, {l.org.x - 1, l.org.y - sz.height - 1},
			      {l.org.x + sz.width + 1, l.org.y + 1}, l.background, cv::FILLED);
		put_text(img, l.text, l.org, 0.33, l.colour);
	}
	return img;
}

// ---------------------------------------------------------------------------------------------
// NAME_trajectory.png

using Series = std::vector<std::optional<double>>;

struct Panel {
	cv::Rect rect;
	double f_max = 1.0;
	double lo = 0.0, hi = 1.0;
	cv::Point2d at(double f, double v) const
	{
		return {rect.x + f / f_max * (rect.width - 1),
			rect.y + (hi - v) / (hi - lo) * (rect.height - 1)};
	}
};

// Label or estimate coordinate per frame; a non-finite number is a gap like a missing value.
Series series(const ClipScore &c, bool labels, int hand, int comp, size_t frames)
{
	Series s(frames);
	for (size_t f = 0; f < frames; ++f) {
		const std::optional<cv::Point2d> *p = nullptr;
		if (labels && f < c.labels.size())
			p = &c.labels[f].hand[hand];
		else if (!labels && f < c.estimates.size())
			p = &c.estimates[f][hand];
		if (p && *p) {
			double v = comp == 0 ? (*p)->x : (*p)->y;
			if (std::isfinite(v))
				s[f] = v;
		}
	}
	return s;
}

void draw_band(cv::Mat &img, const Panel &p, const Series &s, double radius)
{
	if (!(radius > 0.0))
		return;
	for (size_t f = 0; f < s.size(); ++f) {
		if (!s[f])
			continue;
		bool next = f + 1 < s.size() && s[f + 1];
		bool prev = f > 0 && s[f - 1];
		if (next) {
			cv::Point quad[4] = {
				fx(p.at(f, *s[f] + radius)), fx(p.at(f + 1, *s[f + 1] + radius)),
				fx(p.at(f + 1, *s[f + 1] - radius)), fx(p.at(f, *s[f] - radius))};
			cv::fillConvexPoly(img, quad, 4, kBand, cv::LINE_8, kShift);
		} else if (!prev) {
			cv::Point2d a = p.at(f, *s[f] + radius), b = p.at(f, *s[f] - radius);
			cv::rectangle(img, fx(a - cv::Point2d(1.5, 0)), fx(b + cv::Point2d(1.5, 0)),
				      kBand, cv::FILLED, cv::LINE_8, kShift);
		}
	}
}

void draw_series(cv::Mat &img, const Panel &p, const Series &s, const cv::Scalar &colour,
		 int thickness)
{
	for (size_t f = 0; f < s.size(); ++f) {
		if (!s[f])
			continue;
		bool next = f + 1 < s.size() && s[f + 1];
		bool prev = f > 0 && s[f - 1];
		if (next)
			cv::line(img, fx(p.at(f, *s[f])), fx(p.at(f + 1, *s[f + 1])), colour,
				 thickness, cv::LINE_AA, kShift);
		else if (!prev)
			cv::circle(img, fx(p.at(f, *s[f])), cvRound((thickness + 1) * kShiftScale),
				   colour, cv::FILLED, cv::LINE_AA, kShift);
	}
}

cv::Mat draw_trajectory(const ClipScore &c)
{
	const int width = 900, height = 500;
	const int left = 75, right = 880;
	const cv::Rect rects[2] = {cv::Rect(left, 82, right - left, 165),
				   cv::Rect(left, 278, right - left, 165)};
	const char *const comp_name[2] = {"x (px)", "y (px)"};
	const size_t frames =
		std::max({size_t(std::max(c.frames, 0)), c.estimates.size(), c.labels.size()});
	const double radius = std::isfinite(c.radius) && c.radius > 0.0 ? c.radius : 0.0;

	cv::Mat img(height, width, CV_8UC3, kWhite);
	const std::string title = c.name.empty() ? "(unnamed clip)" : one_line(c.name);
	put_text_centred(img, fit_text(title, 0.65, 2, width - 20), {width / 2, 24}, 0.65, kText,
			 2);

	// Legend: line samples so thick/thin and dark/light read the same as in the panels.
	std::vector<std::string> legend = {"right reference", "right estimate", "left reference",
					   "left estimate"};
	if (radius > 0.0)
		legend.push_back("+-radius (" + fixed(radius, 1) + " px)");
	int legend_w = 0;
	for (const std::string &t : legend)
		legend_w += 28 + text_width(t, 0.42, 1) + 18;
	int lx = (width - legend_w) / 2;
	for (size_t i = 0; i < legend.size(); ++i) {
		if (i < 4) {
			int h = int(i) / 2;
			bool ref = i % 2 == 0;
			cv::line(img, {lx, 45}, {lx + 22, 45}, ref ? kRef[h] : kEst[h], ref ? 2 : 1,
				 cv::LINE_AA);
		} else {
			cv::rectangle(img, {lx, 39}, {lx + 22, 51}, kBand, cv::FILLED);
		}
		put_text(img, legend[i], {lx + 28, 50}, 0.42, kText);
		lx += 28 + text_width(legend[i], 0.42, 1) + 18;
	}

	const double f_max = frames > 1 ? double(frames - 1) : 1.0;
	const double f_step = std::max(1.0, nice_step(f_max, 10)); // frames are whole
	for (int comp = 0; comp < 2; ++comp) {
		Series ref[2], est[2];
		double lo = INFINITY, hi = -INFINITY;
		for (int h = 0; h < 2; ++h) {
			ref[h] = series(c, true, h, comp, frames);
			est[h] = series(c, false, h, comp, frames);
			for (const Series *s : {&ref[h], &est[h]}) {
				double pad = s == &ref[h] ? radius : 0.0;
				for (const std::optional<double> &v : *s) {
					if (v) {
						lo = std::min(lo, *v - pad);
						hi = std::max(hi, *v + pad);
					}
				}
			}
		}
		if (!(lo <= hi)) {
			lo = 0.0;
			hi = 1.0;
		}
		if (hi - lo < 1.0) {
			double mid = (lo + hi) / 2;
			lo = mid - 0.5;
			hi = mid + 0.5;
		}
		const double v_step = nice_step(hi - lo, 5);
		Panel p;
		p.rect = rects[comp];
		p.f_max = f_max;
		p.lo = std::floor(lo / v_step) * v_step;
		p.hi = std::ceil(hi / v_step) * v_step;
		if (p.hi <= p.lo)
			p.hi = p.lo + v_step;

		const cv::Rect &r = p.rect;
		put_text(img, comp_name[comp], {r.x - 60, r.y - 8}, 0.45, kText);
		for (double v = p.lo; v <= p.hi + v_step * 1e-6; v += v_step) {
			int y = cvRound(p.at(0, v).y);
			cv::line(img, {r.x, y}, {r.br().x - 1, y}, kGrid, 1);
			cv::line(img, {r.x - 5, y}, {r.x, y}, kAxis, 1);
			put_text_right(img, tick_label(v, v_step), {r.x - 8, y + 5}, 0.4, kText);
		}
		for (double f = 0.0; f <= f_max + f_step * 1e-6; f += f_step) {
			int x = cvRound(p.at(f, p.lo).x);
			cv::line(img, {x, r.y}, {x, r.br().y - 1}, kGrid, 1);
			cv::line(img, {x, r.br().y}, {x, r.br().y + 4}, kAxis, 1);
			if (comp == 1)
				put_text_centred(img, tick_label(f, f_step), {x, r.br().y + 18},
						 0.4, kText);
		}

		// Bands first, then references, then estimates on top so a perfect estimate
		// still shows as a thin line inside its thick reference.
		for (int h = 0; h < 2; ++h)
			draw_band(img, p, ref[h], radius);
		for (int h = 0; h < 2; ++h)
			draw_series(img, p, ref[h], kRef[h], 2);
		for (int h = 0; h < 2; ++h)
			draw_series(img, p, est[h], kEst[h], 1);
		cv::rectangle(img, r, kAxis, 1);
		if (frames == 0)
			put_text_centred(img, "no frames", {r.x + r.width / 2, r.y + r.height / 2},
					 0.5, kMuted);
	}
	put_text_centred(img, "frame", {(left + right) / 2, 485}, 0.45, kText);
	return img;
}

bool write_png(const fs::path &path, const cv::Mat &img, std::string *error)
{
	try {
		if (cv::imwrite(path.string(), img))
			return true;
	} catch (const cv::Exception &e) {
		return fail(error, "cannot write " + quoted(path.string()) + ": " + e.what());
	}
	return fail(error, "cannot write " + quoted(path.string()));
}

} // namespace

bool write_report(const std::string &dir, const ReportMeta &meta,
		  const std::vector<ClipScore> &clips, const OverallScore &overall,
		  std::string *error)
{
	const fs::path root(dir);
	std::error_code ec;
	fs::create_directories(root, ec);
	std::error_code ec_dir;
	if (ec || !fs::is_directory(root, ec_dir)) {
		std::string why = ec ? ec.message() : "not a directory";
		return fail(error, "cannot create report directory " + quoted(dir) + ": " + why);
	}

	// Distinct clips could sanitize to one name; a suffix keeps every plot.
	std::vector<std::string> plot_files;
	std::set<std::string> used;
	for (const ClipScore &c : clips) {
		std::string base = sanitize(c.name), name = base;
		for (int k = 2; used.count(name); ++k)
			name = base + "_" + std::to_string(k);
		used.insert(name);
		plot_files.push_back(name + "_trajectory.png");
	}

	if (!write_png(root / "lambda.png", draw_lambda_chart(clips), error))
		return false;
	for (size_t i = 0; i < clips.size(); ++i)
		if (!write_png(root / plot_files[i], draw_trajectory(clips[i]), error))
			return false;

	int successes = 0;
	for (const ClipScore &c : clips)
		successes += clip_success(c) ? 1 : 0;

	std::ostringstream md;
	md.imbue(std::locale::classic());
	md << "# Evaluation report: mode " << one_line(meta.mode) << ", preset "
	   << one_line(meta.preset) << ", clips " << one_line(meta.clips_dir) << "\n\n";
	md << "## Overall\n\n";
	md << "| Measure | Value |\n|---|---|\n";
	md << "| Mean lambda | " << fixed(overall.mean_lambda, 3) << " |\n";
	md << "| Success rate | " << fixed(overall.success_rate, 3) << " (" << successes << " of "
	   << clips.size() << " clips) |\n";
	md << "| Swaps | " << overall.swaps << " |\n";
	md << "| Evaluated hands | " << overall.evaluated_hands << " |\n\n";
	md << "Lambda is the fraction of a hand's labelled frames whose estimate lies within the "
	      "clip's radius. A clip succeeds when the mean lambda of its evaluated hands is above "
	   << fixed(kSuccessThreshold, 1)
	   << ". Right and left are the signer's own hands; a cell reads lambda (labelled frames), "
	      "\"-\" when the hand is never labelled.\n\n";
	md << "![Lambda per clip and hand](lambda.png)\n\n";
	md << "## Clips\n\n";
	md << "| Clip | Frames | Radius (px) | Right lambda (evaluated) | "
	      "Left lambda (evaluated) | Swaps | Success |\n";
	md << "|---|---:|---:|---:|---:|---:|---|\n";
	for (const ClipScore &c : clips) {
		md << "| " << table_cell(c.name) << " | " << c.frames << " | " << fixed(c.radius, 1)
		   << " | " << hand_cell(c.hands[0]) << " | " << hand_cell(c.hands[1]) << " | "
		   << c.swaps << " | " << (clip_success(c) ? "yes" : "no") << " |\n";
	}
	md << "\n## Trajectories\n\n";
	for (size_t i = 0; i < clips.size(); ++i) {
		std::string name = alt_text(clips[i].name);
		md << "### " << one_line(clips[i].name) << "\n\n";
		md << "[" << plot_files[i] << "](" << plot_files[i] << ")\n\n";
		md << "![Trajectories of " << name << "](" << plot_files[i] << ")\n\n";
	}

	const fs::path md_path = root / "report.md";
	std::ofstream out(md_path, std::ios::binary | std::ios::trunc);
	if (!out)
		return fail(error, "cannot open " + quoted(md_path.string()) + " for writing");
	out << md.str();
	out.close();
	if (!out)
		return fail(error, "cannot write " + quoted(md_path.string()));
	return true;
}

} // namespace handtrack
