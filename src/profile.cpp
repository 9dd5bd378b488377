#include "handtrack/profile.hpp"

#include "handtrack/data_files.hpp"

#include <nlohmann/json.hpp>

#include <cstdlib>
#include <fstream>

namespace handtrack
{

std::string default_profiles_path()
{
	if (const char *env = std::getenv("HANDTRACK_PROFILES"); env && *env)
		return env;
	return shipped_file("profiles/profiles.json", HANDTRACK_DEFAULT_PROFILES);
}

bool parse_size(const std::string &text, cv::Size &out)
{
	int w = 0, h = 0;
	char x = 0, rest = 0;
	if (std::sscanf(text.c_str(), "%d%c%d%c", &w, &x, &h, &rest) != 3 || x != 'x')
		return false;
	if (w < 16 || h < 16 || w > 8192 || h > 8192)
		return false;
	out = cv::Size(w, h);
	return true;
}

namespace
{

bool fail(std::string *error, const std::string &message)
{
	if (error)
		*error = message;
	return false;
}

bool read_profile(const std::string &where, const nlohmann::json &j, Profile &p, std::string *error)
{
	if (!j.is_object())
		return fail(error, where + ": not an object");
	const auto need = [&](const char *key, nlohmann::json::value_t type,
			      const char *what) -> const nlohmann::json * {
		const auto it = j.find(key);
		if (it == j.end()) {
			fail(error, where + ": missing \"" + key + "\"");
			return nullptr;
		}
		const bool ok = type == nlohmann::json::value_t::number_unsigned
					? it->is_number_integer()
					: it->type() == type;
		if (!ok) {
			fail(error, where + ": \"" + key + "\" must be " + what);
			return nullptr;
		}
		return &*it;
	};
	using V = nlohmann::json::value_t;
	const nlohmann::json *board = need("board", V::string, "a string");
	const nlohmann::json *size = board ? need("size", V::string, "a string \"WxH\"") : nullptr;
	const nlohmann::json *fps = size ? need("fps", V::number_unsigned, "an integer") : nullptr;
	const nlohmann::json *mem =
		fps ? need("memory_mb", V::number_unsigned, "an integer") : nullptr;
	const nlohmann::json *mode = mem ? need("mode", V::string, "T, DT or DTL") : nullptr;
	const nlohmann::json *ring =
		mode ? need("ring_slots", V::number_unsigned, "an integer") : nullptr;
	const nlohmann::json *threads =
		ring ? need("threads", V::number_unsigned, "an integer") : nullptr;
	if (!threads)
		return false;
	p.board = board->get<std::string>();
	if (!parse_size(size->get<std::string>(), p.size))
		return fail(error, where + ": \"size\" is \"" + size->get<std::string>() +
					   "\"; allowed WxH with sides 16..8192");
	const auto in_range = [&](const char *key, long v, long lo, long hi) {
		if (v >= lo && v <= hi)
			return true;
		return fail(error, where + ": \"" + key + "\" is " + std::to_string(v) +
					   "; allowed " + std::to_string(lo) + ".." +
					   std::to_string(hi));
	};
	if (!in_range("fps", fps->get<long>(), 1, 1000) ||
	    !in_range("memory_mb", mem->get<long>(), 1, 1 << 20) ||
	    !in_range("ring_slots", ring->get<long>(), 2, 64) ||
	    !in_range("threads", threads->get<long>(), 1, 64))
		return false;
	p.fps = double(fps->get<long>());
	p.memory_mb = int(mem->get<long>());
	p.ring_slots = int(ring->get<long>());
	p.threads = int(threads->get<long>());
	p.camera_buffers = 4;
	if (const auto it = j.find("camera_buffers"); it != j.end()) {
		if (!it->is_number_unsigned())
			return fail(error, where + ": \"camera_buffers\" must be an integer");
		if (!in_range("camera_buffers", it->get<long>(), 2, 32))
			return false;
		p.camera_buffers = int(it->get<long>());
	}
	std::string mode_error;
	if (!parse_mode(mode->get<std::string>(), p.mode, &mode_error))
		return fail(error, where + ": \"mode\": " + mode_error);
	p.sets.clear();
	if (const auto it = j.find("set"); it != j.end()) {
		if (!it->is_array())
			return fail(error, where + ": \"set\" must be an array of \"KEY=VALUE\"");
		Config probe = Config::defaults();
		for (const nlohmann::json &kv : *it) {
			if (!kv.is_string())
				return fail(error,
					    where + ": \"set\" must be an array of \"KEY=VALUE\"");
			const std::string text = kv.get<std::string>();
			const auto eq = text.find('=');
			std::string why;
			if (eq == std::string::npos ||
			    !probe.set(text.substr(0, eq), text.substr(eq + 1), &why))
				return fail(error, where + ": \"set\": '" + text + "': " +
							   (why.empty() ? "not KEY=VALUE" : why));
			p.sets.push_back(text);
		}
		std::string why;
		if (!probe.validate(&why))
			return fail(error, where + ": \"set\": " + why);
	}
	return true;
}

} // namespace

bool load_profiles(const std::string &path, std::vector<Profile> &out, std::string *error)
{
	out.clear();
	std::ifstream in(path);
	if (!in)
		return fail(error, "cannot read profiles file '" + path + "'");
	const nlohmann::json doc = nlohmann::json::parse(in, nullptr, false);
	if (doc.is_discarded())
		return fail(error, path + ": not valid JSON");
	if (!doc.is_object() || doc.value("version", 0) != 1)
		return fail(error, path + ": \"version\" must be 1");
	const auto profiles = doc.find("profiles");
	if (profiles == doc.end() || !profiles->is_object() || profiles->empty())
		return fail(error,
			    path + ": \"profiles\" must be an object with at least one entry");
	for (const auto &[name, body] : profiles->items()) {
		Profile p;
		p.name = name;
		if (!read_profile(path + ": profile \"" + name + "\"", body, p, error))
			return false;
		out.push_back(p);
	}
	return true;
}

bool find_profile(const std::string &path, const std::string &name, Profile &out,
		  std::string *error)
{
	std::vector<Profile> all;
	if (!load_profiles(path, all, error))
		return false;
	std::string names;
	for (const Profile &p : all) {
		if (p.name == name) {
			out = p;
			return true;
		}
		names += (names.empty() ? "" : ", ") + p.name;
	}
	return fail(error, "unknown profile '" + name + "' in " + path + "; there are: " + names);
}

} // namespace handtrack
