// Every parameter of the pipeline, in one place. Two presets fill it:
// thesis()  - ALGORITHM.md section 1 exactly, every value the thesis' own;
// defaults() - the same stages, tuned on real footage (docs/ARCHITECTURE.md
//              gives the measurement behind each departure).
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace handtrack
{

struct FaceConfig {
	std::string cascade_path =
		"/usr/share/opencv4/haarcascades/haarcascade_frontalface_default.xml";
	double scale_factor = 1.1; // cv::CascadeClassifier::detectMultiScale
	int min_neighbors = 3;
	double min_size_fraction = 0.1; // smallest face, as a fraction of the frame height
	int detect_interval = 1;        // run the cascade every N frames (1 = every frame)
	bool top_half_only = false;     // search only the image's top half
	int detect_width = 0;           // downscale to this width before detecting; 0 = as is
	// Frames a face is kept after the cascade last found it (0 = forget at once).
	int hold_frames = 0;
	// Default preset: a detection far from the face already known (more than
	// this many face widths away, or of a very different size) is taken for
	// a false hit (often a hand) unless the known face is older than
	// relocate_after_frames. 0 = accept every detection, as the thesis does.
	double max_jump_widths = 0.0;
	int relocate_after_frames = 30;
	double max_centre_height =
		1.0; // a face centre below this fraction of the height is no face
	// While the jump rule above holds (a face known, seen at most
	// relocate_after_frames ago), the cascade searches only a square of this
	// many face widths either side of the known face's centre, for faces of
	// 0.6 to 1.6 times its width: everything outside would be rejected anyway.
	// 0 = the whole search area every time. The reference kernels ignore it.
	double search_margin_widths = 0.0;
	// Around a known face: shrink the region so the face spans this many
	// pixels (0 = as is), and run the cascade every local_interval frames.
	int local_face_px = 0;
	int local_interval = 1;
	// ... and, while the last search found it, look only for faces from
	// 1/ratio to ratio times its width (after a miss: the jump rule's 1.6).
	double local_size_ratio = 1.6;
};

struct SkinConfig {
	int hue_bins = 30; // over OpenCV's hue range 0..180
	int sat_bins = 32; // over 0..256
	// Disc around the nose (the centre of the face box), radius = fraction x face width.
	double sample_radius_fraction = 0.2;
	int threshold = 200; // on the 0..255 back-projection
	// --- departures (off in the thesis preset) ---
	double histogram_blur_sigma = 0.0; // Gaussian smoothing of the histogram, in bins
	// Divide the face histogram by the whole frame's colour histogram (a Bayes
	// ratio), so that colours common in the background lose probability.
	bool background_ratio = false;
	double ratio_prior = 0.0;       // weight of the frame histogram in the ratio
	int min_value = 0;              // ignore pixels darker than this (V channel)
	int min_saturation = 0;         // ignore greyish pixels (S channel)
	double model_update_rate = 1.0; // 1 = replace the model on each face; <1 = blend
	int probability_blur = 0;       // Gaussian smoothing radius of the map, pixels (0 = none)
};

struct BackgroundConfig {
	bool enabled = true;
	int history = 500; // MOG2 defaults (Zivkovic 2004, OpenCV 4.6)
	double var_threshold = 16.0;
	bool detect_shadows = true; // shadows are marked 127 and do not count as foreground
	int update_every = 2;       // the model learns on every N-th frame
	// The model runs on the frame shrunk by this factor each way (INTER_AREA), its mask
	// brought back by nearest neighbour: 2 costs MOG2 a quarter. 1 = the frame as it is.
	int downscale = 1;
	double learning_rate = -1.0; // -1 = OpenCV's automatic rate
	// Where foreground is required. Everywhere: skin AND foreground, the
	// thesis' rule. FaceZone: only inside the zone of the face and neck
	// (where a hand in front of the face must be told from the face by its
	// motion); elsewhere skin alone counts, so still hands are never absorbed.
	enum class Require { Everywhere, FaceZone } require = Require::Everywhere;
	// The face zone: an ellipse around the face box with these half-axes as
	// multiples of the box's half width and half height, plus the neck below.
	double face_zone_width = 1.2;
	double face_zone_height = 1.3;
	double neck_zone_width = 0.8;  // x face width
	double neck_zone_height = 0.6; // x face height, below the face box
};

struct ClusterConfig {
	int noise_min_area = 10;              // components below this many pixels are noise
	double min_area_face_fraction = 0.25; // drop components smaller than this x face area
	// With no face known, the size filter uses this fraction of the frame area instead.
	double min_area_frame_fraction = 0.002;
	int open_radius = 0;  // morphological opening before labelling (0 = none)
	int close_radius = 0; // morphological closing before labelling (0 = none)
	// Closing of the foreground-skin image kept only where the skin mask is
	// set: fills holes inside a hand (0 = none).
	int fill_skin_radius = 0;
};

struct TrackingConfig {
	double ellipse_scale = 1.0;    // ellipse axes = scale x sqrt(eigenvalue)
	bool predict = true;           // C(t) = 2 C(t-1) - C(t-2)
	double velocity_damping = 1.0; // 1 = the thesis' constant velocity
	// While both hands share one cluster, each centre is this blend of its
	// prediction and its assigned pixels' mean, and its shape is held
	// (0 = the thesis: the assigned pixels alone).
	double merge_momentum = 0.0;
	// While merged, a hand is first sought by its grey template from the
	// last frame it was alone (normalised cross-correlation); a match at or
	// above this score places it (0 = off).
	double merge_template_score = 0.0;
	bool stationary_repair = true;
	double repair_fraction = 0.5; // repair when inside pixels < fraction x pi alpha beta
	int lost_after_frames = 1;    // frames with no cluster before a hand is lost
	// Where a hand's pixels run longer than a hand (a bare wrist or forearm
	// in the cluster), keep only a hand's length at the distal end (future
	// work 7.3.1): the upper end of a steep cluster, the end nearer the body's
	// midline of a flat one.
	bool hand_end_of_arm = false;
	double hand_length = 1.0; // a hand's length, in face-box heights
	// Only pixel sets longer than this many hand lengths are cropped.
	double hand_end_min_lengths = 1.2;
	// The distal end is the end that moves, when one end has at least this
	// many moving pixels and this many times the other's.
	int hand_end_motion_pixels = 20;
	double hand_end_motion_ratio = 2.0;
	// How a hand without a hypothesis is (re)started. BottomCorners: the
	// thesis' rule (nearest the image's bottom-left is RIGHT, bottom-right
	// LEFT). FaceSides: candidates on the image-left of the face centre are
	// RIGHT, on its right LEFT; clusters inside the face zone are not hands;
	// one cluster holding both hands is split at its centre.
	enum class Init { BottomCorners, FaceSides } init = Init::BottomCorners;
	// FaceSides: a cluster holds both hands when, with no other candidate,
	// its area exceeds this multiple of the face box area ...
	double init_split_face_fraction = 0.6;
	// ... or when it lies within this many face widths of the face's
	// vertical midline (hands held together in front of the body).
	double init_split_midline_widths = 0.0;
	// Default preset: each active hand's previous cluster hull counts as
	// foreground, every frame (the thesis' repair, made unconditional), so a
	// hand that stops is kept while static skin elsewhere fades into the
	// background model.
	bool keep_previous_hull = false;
	// With keep_previous_hull: the predicted ellipse, its axes times this,
	// is kept as foreground too (0 = the hull alone).
	double keep_ellipse_scale = 0.0;
	// Default preset: a hand without a hypothesis is started from skin alone
	// outside the face zone (plus moving skin inside it), so that a hand that
	// never moved can be found; tracking itself keeps the foreground rule.
	bool init_from_static_skin = false;
	// Initial candidates: centre within this many face widths of the face
	// centre horizontally, and not above the face centre by more than
	// init_max_above face heights (0 = no limit).
	double init_max_side_widths = 0.0;
	double init_max_above = 0.0;
	// FaceSides: weight of a still pixel against a moving one when choosing
	// among candidates (1 = by area alone).
	double init_still_weight = 1.0;
	// FaceSides with a detector (DT): a candidate the detector calls a hand
	// (score >= init_hand_threshold) weighs init_hand_boost times more.
	double init_hand_boost = 1.0;
	double init_hand_threshold = 0.5;
};

// Detection phase (ALGORITHM.md section 2): a classifier asks of each cluster
// "is this a hand?" before a hand starts on it, and re-asks of the tracked hands.
struct DetectionConfig {
	// The model file (`handtrack train`); empty = the shipped model.
	std::string model;
	double threshold = 0.5; // hand when the classifier's score is at least this
	// A tracked hand's own cluster is checked every N frames (the thesis checks
	// the clusters after every association: 1) and the hand is dropped after
	// this many checks in a row call it no hand (0 = never dropped).
	int verify_every = 1;
	int verify_misses = 1;
	// Only clusters called a hand may start one (the thesis); false: any
	// candidate may, and the start rule prefers those called a hand.
	bool start_only_hands = true;
	// The region classified: the cluster's box grown by this fraction per side.
	double box_margin = 0.0;
	// Classify the region in the frame as captured rather than at processing size.
	bool source_resolution = false;
};

// Learning phase (ALGORITHM.md section 3): SIFT features of each confirmed
// hand go into that hand's own database; they choose among the clusters a
// prediction meets, and re-acquire a lost hand with its identity.
struct LearningConfig {
	// Learn from each tracked hand the detector confirms, every N frames
	// (the thesis: every frame).
	int learn_every = 1;
	double box_enlarge = 0.25; // the box grows by this fraction of its size (a quarter)
	int capacity = 500;        // descriptors per hand's database (fixed memory)
	// SIFT (Lowe 2004) as cv::SIFT: at most this many keypoints per region
	// (0 = all), and its contrast threshold.
	int sift_features = 0;
	double sift_contrast = 0.04;
	// Regions are taken from the frame as captured, and scaled so that their
	// longer side is at most max_region pixels (0 = no limit).
	bool source_resolution = false;
	int max_region = 0;
	// FLANN randomised KD-trees (Muja & Lowe 2009): trees, and leaves checked per query.
	// 0 trees: exact search, each query against every entry (no index).
	int flann_trees = 4;
	int flann_checks = 32;
	// The index is rebuilt when the entries written since its build, or its
	// entries changed since, pass this fraction of it; until then those are
	// searched by brute force beside it (0 = rebuild on every change).
	double rebuild_fraction = 0.25;
	// Matches kept: distance below twice the minimum (the thesis), and, when
	// above zero, below this absolute L2 distance too.
	double max_match_distance = 0.0;
	// A new feature whose nearest neighbour in the other hand's database is
	// nearer than this sits in both: it goes into neither, and the other's
	// copy is dropped (the thesis' future work; 0 = off).
	double overlap_distance = 0.0;
	// Re-acquire a lost hand on the candidate with the most votes, if at least this many.
	int recover_min_votes = 1;
	// For this many frames after a hand with a database is lost, the start
	// rule may give it only a candidate of which at least hold_moving_fraction
	// of the pixels move (hands move; a skin-coloured object at rest beside
	// where the hand was does not); else only its database re-acquires it.
	// 0 = no hold.
	int recover_only_frames = 0;
	double hold_moving_fraction = 0.5;
	// A vote overturns the association's choice (rule 3) only with at least
	// vote_margin times that cluster's votes and at least overturn_min_votes
	// (1 and 1: any majority, the thesis).
	double vote_margin = 1.0;
	int overturn_min_votes = 1;
	// When the detector calls exactly one of a prediction's clusters a hand,
	// that one is taken without a vote (the thesis).
	bool detector_decides = true;
	// Candidates matched per hand and frame, largest first (bounds the cost).
	int max_candidates = 4;
};

// The pipeline configuration of the thesis' three prototypes.
enum class Mode { T, DT, DTL };
const char *mode_name(Mode m);
// "T", "DT" or "DTL"; false with *error otherwise.
bool parse_mode(std::string_view name, Mode &out, std::string *error);

enum class Preset { Thesis, Default };

// Fast: the fused and SIMD stages (colour and skin in one pass, run-length
// labelling with moments, the face searched around the last face).
// Reference: the same method as plain OpenCV calls and row loops; the
// baseline `handtrack bench` measures against and the tests' oracle.
enum class Kernels { Fast, Reference };

// What one parameter takes, for readers of typed files (handtrackd's TOML config file), which
// must refuse a string where a number belongs rather than parse it.
struct ParameterInfo {
	enum class Type { Bool, Integer, Number, Text, Choice } type = Type::Text;
	std::vector<std::string> choices; // Choice: the names it takes
	// Integer and Number: the range validate() enforces, when it has one.
	bool ranged = false;
	double lo = 0.0, hi = 0.0;
};

struct Config {
	Preset preset = Preset::Thesis;
	Mode mode = Mode::T;      // set by the tools' --mode, not by --set
	int processing_width = 0; // resize frames to this width before tracking; 0 = as is
	Kernels kernels = Kernels::Fast;
	// The fast kernels with the reference learning stage (cv::SIFT, OpenCV's distances),
	// whose results differ in the last bits: so the tests can compare every other stage of
	// DTL bit for bit. Not a user parameter.
	bool reference_learning = false;
	FaceConfig face;
	SkinConfig skin;
	BackgroundConfig background;
	ClusterConfig clusters;
	TrackingConfig tracking;
	DetectionConfig detection;
	LearningConfig learning;

	static Config thesis();
	static Config defaults();
	// "thesis" or "default"; false (and *error set) for anything else.
	static bool from_preset_name(std::string_view name, Config &out, std::string *error);
	// The named preset, then each "KEY=VALUE" of overrides over it, then validate: how the
	// tools build their configuration from --preset and --set.
	static bool from_preset_and_overrides(std::string_view preset,
					      const std::vector<std::string> &overrides,
					      Config &out, std::string *error);

	// Sets one parameter by its dotted name ("skin.threshold", "face.detect_width",
	// "background.require"). False with *error naming the key, the value and
	// what is allowed.
	bool set(std::string_view key, std::string_view value, std::string *error);
	// The type and range of the parameter of that name; false if there is none.
	static bool parameter_info(std::string_view key, ParameterInfo &out);
	// Checks every value's range; false with *error naming the key, its
	// value and the allowed range.
	bool validate(std::string *error) const;
	// Every parameter as "key = value" lines, in declaration order.
	std::string describe() const;
};

const char *preset_name(Preset p);

} // namespace handtrack
