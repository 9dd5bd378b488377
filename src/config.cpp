#include "handtrack/config.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <functional>
#include <limits>
#include <sstream>
#include <type_traits>

namespace handtrack
{

Config Config::thesis()
{
	// The member initialisers are the thesis' values (ALGORITHM.md section 1).
	Config c;
	c.preset = Preset::Thesis;
	return c;
}

Config Config::defaults()
{
	// Each departure from thesis() is measured with `handtrack eval`; the
	// reasons are in docs/ARCHITECTURE.md ("The default preset").
	Config c;
	c.preset = Preset::Default;
	c.processing_width = 320;

	c.face.detect_width = 320;
	c.face.detect_interval = 1;
	c.face.min_size_fraction = 0.08;
	c.face.hold_frames = 10;
	c.face.max_jump_widths = 0.75;
	c.face.max_centre_height = 0.5;
	// The search around the known face (FaceConfig::search_margin_widths and
	// the local_* keys) stays off: it is 4x cheaper and scores as well on the
	// real clips, but its boxes differ from the whole-area search's by a few
	// pixels and the crossing scene then loses the left hand
	// (docs/results/performance.md).

	c.skin.hue_bins = 30;
	c.skin.sat_bins = 32;
	c.skin.sample_radius_fraction = 0.3;
	c.skin.histogram_blur_sigma = 1.0;
	c.skin.threshold = 80;
	c.skin.model_update_rate = 0.15;
	c.skin.background_ratio = true;
	c.skin.ratio_prior = 0.0005;

	c.clusters.open_radius = 0;
	c.clusters.close_radius = 0;
	c.clusters.fill_skin_radius = 1;
	c.clusters.min_area_face_fraction = 0.05;

	c.background.require = BackgroundConfig::Require::Everywhere;
	c.tracking.keep_previous_hull = true;
	c.tracking.init_from_static_skin = true;
	c.tracking.init_max_side_widths = 2.5;
	c.tracking.init_max_above = 0.5;
	c.tracking.init_still_weight = 0.25;
	c.tracking.keep_ellipse_scale = 1.0;
	c.tracking.merge_momentum = 0.5;
	c.tracking.merge_template_score = 0.7;
	c.tracking.init_split_midline_widths = 0.5;
	c.tracking.hand_end_of_arm = true;
	c.tracking.hand_length = 0.8;
	c.tracking.hand_end_min_lengths = 1.1;
	c.tracking.init = TrackingConfig::Init::FaceSides;
	c.tracking.ellipse_scale = 2.0;
	c.tracking.lost_after_frames = 1;

	// DT: the detector, trained on still photographs, misses many of the blurred
	// hands of real footage (docs/results/detection.md, ARCHITECTURE.md), so as a
	// gate it loses hands T keeps. It ranks instead: a candidate called a hand is
	// preferred when a hand starts, and tracked hands are not dropped by it.
	c.detection.start_only_hands = false;
	c.detection.verify_misses = 0;
	c.tracking.init_hand_boost = 4.0;
	c.tracking.init_hand_threshold = 0.4;

	// DTL: see ARCHITECTURE.md, "The learning phase (DTL)".
	c.learning.source_resolution = true;
	c.learning.max_region = 160;
	c.learning.detector_decides = false;
	c.learning.max_match_distance = 200;
	c.learning.recover_min_votes = 6;
	c.learning.recover_only_frames = 150;
	c.learning.learn_every = 3;
	c.learning.overlap_distance = 150;
	c.learning.overturn_min_votes = 6;
	// Exact search: at 500 entries a hand it costs about what the KD-trees' rebuilds did,
	// finds the true nearest, and allocates nothing (same eval figures: ARCHITECTURE.md).
	c.learning.flann_trees = 0;
	return c;
}

bool Config::from_preset_name(std::string_view name, Config &out, std::string *error)
{
	if (name == "thesis") {
		out = thesis();
		return true;
	}
	if (name == "default") {
		out = defaults();
		return true;
	}
	if (error)
		*error = "unknown preset '" + std::string(name) + "' (expected thesis or default)";
	return false;
}

bool Config::from_preset_and_overrides(std::string_view preset,
				       const std::vector<std::string> &overrides, Config &out,
				       std::string *error)
{
	Config config;
	if (!from_preset_name(preset, config, error))
		return false;
	for (const std::string &kv : overrides) {
		const auto eq = kv.find('=');
		if (eq == std::string::npos) {
			if (error)
				*error = "--set '" + kv + "': expected KEY=VALUE";
			return false;
		}
		if (!config.set(kv.substr(0, eq), kv.substr(eq + 1), error))
			return false;
	}
	if (!config.validate(error))
		return false;
	out = config;
	return true;
}

const char *mode_name(Mode m)
{
	switch (m) {
	case Mode::T:
		return "T";
	case Mode::DT:
		return "DT";
	case Mode::DTL:
		return "DTL";
	}
	return "?";
}

bool parse_mode(std::string_view name, Mode &out, std::string *error)
{
	for (Mode m : {Mode::T, Mode::DT, Mode::DTL})
		if (name == mode_name(m)) {
			out = m;
			return true;
		}
	if (error)
		*error = "unknown mode '" + std::string(name) + "' (expected T, DT or DTL)";
	return false;
}

const char *preset_name(Preset p)
{
	return p == Preset::Thesis ? "thesis" : "default";
}

} // namespace handtrack

namespace handtrack
{

namespace
{

// One parameter: its name, how to print it and how to parse it.
struct Field {
	std::string name;
	std::function<std::string(const Config &)> get;
	std::function<bool(Config &, std::string_view, std::string &)> set;
	ParameterInfo::Type type = ParameterInfo::Type::Text;
	std::vector<std::string> choices; // a Choice's names
};

template <typename T> constexpr ParameterInfo::Type type_of()
{
	if constexpr (std::is_same_v<T, bool>)
		return ParameterInfo::Type::Bool;
	else if constexpr (std::is_integral_v<T>)
		return ParameterInfo::Type::Integer;
	else if constexpr (std::is_floating_point_v<T>)
		return ParameterInfo::Type::Number;
	else
		return ParameterInfo::Type::Text;
}

template <typename T> bool parse_value(std::string_view text, T &out, std::string &allowed)
{
	const std::string s(text);
	if constexpr (std::is_same_v<T, bool>) {
		allowed = "true or false";
		if (s == "true" || s == "1" || s == "on") {
			out = true;
			return true;
		}
		if (s == "false" || s == "0" || s == "off") {
			out = false;
			return true;
		}
		return false;
	} else if constexpr (std::is_same_v<T, std::string>) {
		out = s;
		return true;
	} else {
		allowed = std::is_integral_v<T> ? "an integer" : "a number";
		char *end = nullptr;
		errno = 0;
		if constexpr (std::is_integral_v<T>) {
			// long long, not long: long is as narrow as int on 32-bit ARM, where an
			// out-of-range value would then read as no integer at all.
			const long long v = std::strtoll(s.c_str(), &end, 10);
			if (s.empty() || *end || errno)
				return false;
			// T(v) would wrap 4294967297 round to 1.
			if (v < static_cast<long long>(std::numeric_limits<T>::min()) ||
			    v > static_cast<long long>(std::numeric_limits<T>::max())) {
				allowed = "an integer from " +
					  std::to_string(std::numeric_limits<T>::min()) + " to " +
					  std::to_string(std::numeric_limits<T>::max());
				return false;
			}
			out = T(v);
		} else {
			const double v = std::strtod(s.c_str(), &end);
			if (s.empty() || *end || errno || !std::isfinite(v))
				return false;
			out = v;
		}
		return true;
	}
}

template <typename T> std::string print_value(const T &v)
{
	if constexpr (std::is_same_v<T, bool>)
		return v ? "true" : "false";
	else if constexpr (std::is_same_v<T, std::string>)
		return v;
	else {
		std::ostringstream o;
		o << v;
		return o.str();
	}
}

template <typename Group, typename T>
Field make_field(const std::string &prefix, const char *name, Group Config::*group,
		 T Group::*member)
{
	return Field{prefix + name,
		     [=](const Config &c) { return print_value(c.*group.*member); },
		     [=](Config &c, std::string_view v, std::string &allowed) {
			     T tmp{};
			     if (!parse_value(v, tmp, allowed))
				     return false;
			     c.*group.*member = tmp;
			     return true;
		     },
		     type_of<T>(),
		     {}};
}

template <typename Group, typename E>
Field make_enum(const std::string &prefix, const char *name, Group Config::*group, E Group::*member,
		std::vector<std::pair<std::string, E>> names)
{
	return Field{prefix + name,
		     [=](const Config &c) {
			     for (const auto &[n, e] : names)
				     if (c.*group.*member == e)
					     return n;
			     return std::string("?");
		     },
		     [=](Config &c, std::string_view v, std::string &allowed) {
			     allowed.clear();
			     for (const auto &[n, e] : names) {
				     if (v == n) {
					     c.*group.*member = e;
					     return true;
				     }
				     allowed += (allowed.empty() ? "" : " or ") + n;
			     }
			     return false;
		     },
		     ParameterInfo::Type::Choice,
		     [&names] {
			     std::vector<std::string> n;
			     for (const auto &name : names)
				     n.push_back(name.first);
			     return n;
		     }()};
}

const std::vector<Field> &fields()
{
	using B = BackgroundConfig;
	using T = TrackingConfig;
	static const std::vector<Field> f = [] {
		std::vector<Field> v;
		v.push_back(Field{"processing_width",
				  [](const Config &c) { return print_value(c.processing_width); },
				  [](Config &c, std::string_view s, std::string &allowed) {
					  return parse_value(s, c.processing_width, allowed);
				  },
				  ParameterInfo::Type::Integer,
				  {}});
		v.push_back(Field{"kernels",
				  [](const Config &c) {
					  return std::string(c.kernels == Kernels::Fast
								     ? "fast"
								     : "reference");
				  },
				  [](Config &c, std::string_view s, std::string &allowed) {
					  allowed = "fast or reference";
					  if (s == "fast")
						  c.kernels = Kernels::Fast;
					  else if (s == "reference")
						  c.kernels = Kernels::Reference;
					  else
						  return false;
					  return true;
				  },
				  ParameterInfo::Type::Choice,
				  {"fast", "reference"}});
		const std::string fa = "face.", sk = "skin.", bg = "background.", cl = "clusters.",
				  tr = "tracking.";
		v.push_back(
			make_field(fa, "cascade_path", &Config::face, &FaceConfig::cascade_path));
		v.push_back(
			make_field(fa, "scale_factor", &Config::face, &FaceConfig::scale_factor));
		v.push_back(
			make_field(fa, "min_neighbors", &Config::face, &FaceConfig::min_neighbors));
		v.push_back(make_field(fa, "min_size_fraction", &Config::face,
				       &FaceConfig::min_size_fraction));
		v.push_back(make_field(fa, "detect_interval", &Config::face,
				       &FaceConfig::detect_interval));
		v.push_back(
			make_field(fa, "top_half_only", &Config::face, &FaceConfig::top_half_only));
		v.push_back(
			make_field(fa, "detect_width", &Config::face, &FaceConfig::detect_width));
		v.push_back(make_field(fa, "hold_frames", &Config::face, &FaceConfig::hold_frames));
		v.push_back(make_field(fa, "max_jump_widths", &Config::face,
				       &FaceConfig::max_jump_widths));
		v.push_back(make_field(fa, "relocate_after_frames", &Config::face,
				       &FaceConfig::relocate_after_frames));
		v.push_back(make_field(fa, "max_centre_height", &Config::face,
				       &FaceConfig::max_centre_height));
		v.push_back(make_field(fa, "search_margin_widths", &Config::face,
				       &FaceConfig::search_margin_widths));
		v.push_back(
			make_field(fa, "local_face_px", &Config::face, &FaceConfig::local_face_px));
		v.push_back(make_field(fa, "local_interval", &Config::face,
				       &FaceConfig::local_interval));
		v.push_back(make_field(fa, "local_size_ratio", &Config::face,
				       &FaceConfig::local_size_ratio));
		v.push_back(make_field(sk, "hue_bins", &Config::skin, &SkinConfig::hue_bins));
		v.push_back(make_field(sk, "sat_bins", &Config::skin, &SkinConfig::sat_bins));
		v.push_back(make_field(sk, "sample_radius_fraction", &Config::skin,
				       &SkinConfig::sample_radius_fraction));
		v.push_back(make_field(sk, "threshold", &Config::skin, &SkinConfig::threshold));
		v.push_back(make_field(sk, "histogram_blur_sigma", &Config::skin,
				       &SkinConfig::histogram_blur_sigma));
		v.push_back(make_field(sk, "background_ratio", &Config::skin,
				       &SkinConfig::background_ratio));
		v.push_back(make_field(sk, "ratio_prior", &Config::skin, &SkinConfig::ratio_prior));
		v.push_back(make_field(sk, "min_value", &Config::skin, &SkinConfig::min_value));
		v.push_back(make_field(sk, "min_saturation", &Config::skin,
				       &SkinConfig::min_saturation));
		v.push_back(make_field(sk, "model_update_rate", &Config::skin,
				       &SkinConfig::model_update_rate));
		v.push_back(make_field(sk, "probability_blur", &Config::skin,
				       &SkinConfig::probability_blur));
		v.push_back(make_field(bg, "enabled", &Config::background, &B::enabled));
		v.push_back(make_field(bg, "history", &Config::background, &B::history));
		v.push_back(
			make_field(bg, "var_threshold", &Config::background, &B::var_threshold));
		v.push_back(
			make_field(bg, "detect_shadows", &Config::background, &B::detect_shadows));
		v.push_back(make_field(bg, "update_every", &Config::background, &B::update_every));
		v.push_back(make_field(bg, "downscale", &Config::background, &B::downscale));
		v.push_back(
			make_field(bg, "learning_rate", &Config::background, &B::learning_rate));
		v.push_back(make_enum(bg, "require", &Config::background, &B::require,
				      {{"everywhere", B::Require::Everywhere},
				       {"face_zone", B::Require::FaceZone}}));
		v.push_back(make_field(bg, "face_zone_width", &Config::background,
				       &B::face_zone_width));
		v.push_back(make_field(bg, "face_zone_height", &Config::background,
				       &B::face_zone_height));
		v.push_back(make_field(bg, "neck_zone_width", &Config::background,
				       &B::neck_zone_width));
		v.push_back(make_field(bg, "neck_zone_height", &Config::background,
				       &B::neck_zone_height));
		v.push_back(make_field(cl, "noise_min_area", &Config::clusters,
				       &ClusterConfig::noise_min_area));
		v.push_back(make_field(cl, "min_area_face_fraction", &Config::clusters,
				       &ClusterConfig::min_area_face_fraction));
		v.push_back(make_field(cl, "min_area_frame_fraction", &Config::clusters,
				       &ClusterConfig::min_area_frame_fraction));
		v.push_back(make_field(cl, "open_radius", &Config::clusters,
				       &ClusterConfig::open_radius));
		v.push_back(make_field(cl, "close_radius", &Config::clusters,
				       &ClusterConfig::close_radius));
		v.push_back(make_field(cl, "fill_skin_radius", &Config::clusters,
				       &ClusterConfig::fill_skin_radius));
		v.push_back(make_field(tr, "ellipse_scale", &Config::tracking, &T::ellipse_scale));
		v.push_back(make_field(tr, "predict", &Config::tracking, &T::predict));
		v.push_back(make_field(tr, "velocity_damping", &Config::tracking,
				       &T::velocity_damping));
		v.push_back(
			make_field(tr, "merge_momentum", &Config::tracking, &T::merge_momentum));
		v.push_back(make_field(tr, "merge_template_score", &Config::tracking,
				       &T::merge_template_score));
		v.push_back(make_field(tr, "stationary_repair", &Config::tracking,
				       &T::stationary_repair));
		v.push_back(
			make_field(tr, "repair_fraction", &Config::tracking, &T::repair_fraction));
		v.push_back(make_field(tr, "lost_after_frames", &Config::tracking,
				       &T::lost_after_frames));
		v.push_back(
			make_field(tr, "hand_end_of_arm", &Config::tracking, &T::hand_end_of_arm));
		v.push_back(make_field(tr, "hand_length", &Config::tracking, &T::hand_length));
		v.push_back(make_field(tr, "hand_end_min_lengths", &Config::tracking,
				       &T::hand_end_min_lengths));
		v.push_back(make_field(tr, "hand_end_motion_pixels", &Config::tracking,
				       &T::hand_end_motion_pixels));
		v.push_back(make_field(tr, "hand_end_motion_ratio", &Config::tracking,
				       &T::hand_end_motion_ratio));
		v.push_back(make_enum(tr, "init", &Config::tracking, &T::init,
				      {{"bottom_corners", T::Init::BottomCorners},
				       {"face_sides", T::Init::FaceSides}}));
		v.push_back(make_field(tr, "init_split_face_fraction", &Config::tracking,
				       &T::init_split_face_fraction));
		v.push_back(make_field(tr, "init_split_midline_widths", &Config::tracking,
				       &T::init_split_midline_widths));
		v.push_back(make_field(tr, "keep_previous_hull", &Config::tracking,
				       &T::keep_previous_hull));
		v.push_back(make_field(tr, "keep_ellipse_scale", &Config::tracking,
				       &T::keep_ellipse_scale));
		v.push_back(make_field(tr, "init_from_static_skin", &Config::tracking,
				       &T::init_from_static_skin));
		v.push_back(make_field(tr, "init_max_side_widths", &Config::tracking,
				       &T::init_max_side_widths));
		v.push_back(
			make_field(tr, "init_max_above", &Config::tracking, &T::init_max_above));
		v.push_back(make_field(tr, "init_still_weight", &Config::tracking,
				       &T::init_still_weight));
		v.push_back(
			make_field(tr, "init_hand_boost", &Config::tracking, &T::init_hand_boost));
		v.push_back(make_field(tr, "init_hand_threshold", &Config::tracking,
				       &T::init_hand_threshold));
		const std::string de = "detection.";
		using D = DetectionConfig;
		v.push_back(make_field(de, "model", &Config::detection, &D::model));
		v.push_back(make_field(de, "threshold", &Config::detection, &D::threshold));
		v.push_back(make_field(de, "verify_every", &Config::detection, &D::verify_every));
		v.push_back(make_field(de, "verify_misses", &Config::detection, &D::verify_misses));
		v.push_back(make_field(de, "start_only_hands", &Config::detection,
				       &D::start_only_hands));
		v.push_back(make_field(de, "box_margin", &Config::detection, &D::box_margin));
		v.push_back(make_field(de, "source_resolution", &Config::detection,
				       &D::source_resolution));
		const std::string le = "learning.";
		using L = LearningConfig;
		v.push_back(make_field(le, "learn_every", &Config::learning, &L::learn_every));
		v.push_back(make_field(le, "box_enlarge", &Config::learning, &L::box_enlarge));
		v.push_back(make_field(le, "capacity", &Config::learning, &L::capacity));
		v.push_back(make_field(le, "sift_features", &Config::learning, &L::sift_features));
		v.push_back(make_field(le, "sift_contrast", &Config::learning, &L::sift_contrast));
		v.push_back(make_field(le, "source_resolution", &Config::learning,
				       &L::source_resolution));
		v.push_back(make_field(le, "max_region", &Config::learning, &L::max_region));
		v.push_back(make_field(le, "flann_trees", &Config::learning, &L::flann_trees));
		v.push_back(make_field(le, "flann_checks", &Config::learning, &L::flann_checks));
		v.push_back(make_field(le, "rebuild_fraction", &Config::learning,
				       &L::rebuild_fraction));
		v.push_back(make_field(le, "max_match_distance", &Config::learning,
				       &L::max_match_distance));
		v.push_back(make_field(le, "overlap_distance", &Config::learning,
				       &L::overlap_distance));
		v.push_back(make_field(le, "recover_min_votes", &Config::learning,
				       &L::recover_min_votes));
		v.push_back(make_field(le, "recover_only_frames", &Config::learning,
				       &L::recover_only_frames));
		v.push_back(make_field(le, "hold_moving_fraction", &Config::learning,
				       &L::hold_moving_fraction));
		v.push_back(make_field(le, "vote_margin", &Config::learning, &L::vote_margin));
		v.push_back(make_field(le, "overturn_min_votes", &Config::learning,
				       &L::overturn_min_votes));
		v.push_back(make_field(le, "detector_decides", &Config::learning,
				       &L::detector_decides));
		v.push_back(
			make_field(le, "max_candidates", &Config::learning, &L::max_candidates));
		return v;
	}();
	return f;
}

} // namespace

bool Config::set(std::string_view key, std::string_view value, std::string *error)
{
	for (const Field &f : fields()) {
		if (f.name != key)
			continue;
		std::string allowed;
		if (f.set(*this, value, allowed))
			return true;
		if (error)
			*error = "bad value '" + std::string(value) + "' for " + f.name +
				 " (expected " + allowed + ")";
		return false;
	}
	if (error)
		*error = "unknown parameter '" + std::string(key) + "' (see `handtrack config`)";
	return false;
}

std::string Config::describe() const
{
	std::string out;
	for (const Field &f : fields())
		out += f.name + " = " + f.get(*this) + "\n";
	return out;
}

} // namespace handtrack

namespace handtrack
{

namespace
{

struct Range {
	const char *key;
	double value, lo, hi;
};

// Each ranged parameter of c with its value and its allowed range.
std::vector<Range> ranges_of(const Config &c)
{
	const FaceConfig &face = c.face;
	const SkinConfig &skin = c.skin;
	const BackgroundConfig &background = c.background;
	const ClusterConfig &clusters = c.clusters;
	const TrackingConfig &tracking = c.tracking;
	const DetectionConfig &detection = c.detection;
	const LearningConfig &learning = c.learning;
	const int processing_width = c.processing_width;
	return {
		{"processing_width", double(processing_width), 0, 8192},
		{"face.scale_factor", face.scale_factor, 1.001, 4},
		{"face.min_neighbors", double(face.min_neighbors), 0, 100},
		{"face.min_size_fraction", face.min_size_fraction, 0, 1},
		{"face.detect_interval", double(face.detect_interval), 1, 1e6},
		{"face.detect_width", double(face.detect_width), 0, 8192},
		{"face.hold_frames", double(face.hold_frames), 0, 2147483647.0},
		{"face.max_jump_widths", face.max_jump_widths, 0, 100},
		{"face.relocate_after_frames", double(face.relocate_after_frames), 0, 1e9},
		{"face.max_centre_height", face.max_centre_height, 0, 1},
		{"face.search_margin_widths", face.search_margin_widths, 0, 100},
		{"face.local_face_px", double(face.local_face_px), 0, 4096},
		{"face.local_interval", double(face.local_interval), 1, 1000},
		{"face.local_size_ratio", face.local_size_ratio, 1.0, 1.6},
		{"skin.hue_bins", double(skin.hue_bins), 1, 180},
		{"skin.sat_bins", double(skin.sat_bins), 1, 256},
		{"skin.sample_radius_fraction", skin.sample_radius_fraction, 0.01, 1},
		{"skin.threshold", double(skin.threshold), 0, 254},
		{"skin.histogram_blur_sigma", skin.histogram_blur_sigma, 0, 20},
		{"skin.ratio_prior", skin.ratio_prior, 0, 1},
		{"skin.min_value", double(skin.min_value), 0, 255},
		{"skin.min_saturation", double(skin.min_saturation), 0, 255},
		{"skin.model_update_rate", skin.model_update_rate, 0.001, 1},
		{"skin.probability_blur", double(skin.probability_blur), 0, 20},
		{"background.history", double(background.history), 1, 1e6},
		{"background.var_threshold", background.var_threshold, 0.01, 1e4},
		{"background.update_every", double(background.update_every), 1, 1e6},
		{"background.downscale", double(background.downscale), 1, 8},
		{"background.learning_rate", background.learning_rate, -1, 1},
		{"background.face_zone_width", background.face_zone_width, 0, 10},
		{"background.face_zone_height", background.face_zone_height, 0, 10},
		{"background.neck_zone_width", background.neck_zone_width, 0, 10},
		{"background.neck_zone_height", background.neck_zone_height, 0, 10},
		{"clusters.noise_min_area", double(clusters.noise_min_area), 0, 1e7},
		{"clusters.min_area_face_fraction", clusters.min_area_face_fraction, 0, 10},
		{"clusters.min_area_frame_fraction", clusters.min_area_frame_fraction, 0, 1},
		{"clusters.open_radius", double(clusters.open_radius), 0, 50},
		{"clusters.close_radius", double(clusters.close_radius), 0, 50},
		{"clusters.fill_skin_radius", double(clusters.fill_skin_radius), 0, 50},
		{"tracking.ellipse_scale", tracking.ellipse_scale, 0.1, 10},
		{"tracking.velocity_damping", tracking.velocity_damping, 0, 2},
		{"tracking.merge_momentum", tracking.merge_momentum, 0, 1},
		{"tracking.merge_template_score", tracking.merge_template_score, 0, 1},
		{"tracking.repair_fraction", tracking.repair_fraction, 0, 1e9},
		{"tracking.lost_after_frames", double(tracking.lost_after_frames), 1, 1e6},
		{"tracking.hand_length", tracking.hand_length, 0.1, 10},
		{"tracking.hand_end_min_lengths", tracking.hand_end_min_lengths, 0.5, 10},
		{"tracking.hand_end_motion_pixels", double(tracking.hand_end_motion_pixels), 0,
		 1e7},
		{"tracking.hand_end_motion_ratio", tracking.hand_end_motion_ratio, 1, 1e3},
		{"tracking.init_split_face_fraction", tracking.init_split_face_fraction, 0, 100},
		{"tracking.init_split_midline_widths", tracking.init_split_midline_widths, 0, 100},
		{"tracking.init_max_side_widths", tracking.init_max_side_widths, 0, 100},
		{"tracking.init_max_above", tracking.init_max_above, 0, 100},
		{"tracking.keep_ellipse_scale", tracking.keep_ellipse_scale, 0, 10},
		{"tracking.init_still_weight", tracking.init_still_weight, 0, 1},
		{"tracking.init_hand_boost", tracking.init_hand_boost, 0, 1e6},
		{"tracking.init_hand_threshold", tracking.init_hand_threshold, 0, 1},
		{"detection.threshold", detection.threshold, 0, 1},
		{"detection.verify_every", double(detection.verify_every), 1, 1e6},
		{"detection.verify_misses", double(detection.verify_misses), 0, 1e6},
		{"detection.box_margin", detection.box_margin, 0, 2},
		{"learning.learn_every", double(learning.learn_every), 1, 1e6},
		{"learning.box_enlarge", learning.box_enlarge, 0, 4},
		{"learning.capacity", double(learning.capacity), 1, 1e6},
		{"learning.sift_features", double(learning.sift_features), 0, 1e5},
		{"learning.sift_contrast", learning.sift_contrast, 0, 1},
		{"learning.max_region", double(learning.max_region), 0, 8192},
		{"learning.flann_trees", double(learning.flann_trees), 0, 64},
		{"learning.flann_checks", double(learning.flann_checks), 1, 1e6},
		{"learning.rebuild_fraction", learning.rebuild_fraction, 0, 1},
		{"learning.max_match_distance", learning.max_match_distance, 0, 1e4},
		{"learning.overlap_distance", learning.overlap_distance, 0, 1e4},
		{"learning.recover_min_votes", double(learning.recover_min_votes), 1, 1e6},
		{"learning.recover_only_frames", double(learning.recover_only_frames), 0, 1e9},
		{"learning.vote_margin", learning.vote_margin, 1, 1e6},
		{"learning.overturn_min_votes", double(learning.overturn_min_votes), 1, 1e6},
		{"learning.hold_moving_fraction", learning.hold_moving_fraction, 0.01, 1},
		{"learning.max_candidates", double(learning.max_candidates), 1, 1000},
	};
}

} // namespace

bool Config::parameter_info(std::string_view key, ParameterInfo &out)
{
	for (const Field &f : fields()) {
		if (f.name != key)
			continue;
		out = ParameterInfo{};
		out.type = f.type;
		out.choices = f.choices;
		for (const Range &r : ranges_of(Config{}))
			if (key == r.key) {
				out.ranged = true;
				out.lo = r.lo;
				out.hi = r.hi;
			}
		return true;
	}
	return false;
}

bool Config::validate(std::string *error) const
{
	for (const Range &r : ranges_of(*this))
		if (!(r.value >= r.lo && r.value <= r.hi)) {
			if (error) {
				std::ostringstream o;
				o << r.key << " = " << r.value << " is out of range [" << r.lo
				  << ", " << r.hi << "]";
				*error = o.str();
			}
			return false;
		}
	return true;
}

} // namespace handtrack
