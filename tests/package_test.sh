#!/usr/bin/env bash
# The Debian package: built with cpack from this build folder, then checked with dpkg-deb -c
# (the files) and -I (the dependencies), and run from where it was unpacked, to show that an
# installed handtrackd finds its own data (share/handtrack beside bin) and not the source tree's.
# Usage: tests/package_test.sh BUILD_DIR
set -euo pipefail
build=$1
work=$(mktemp -d /tmp/htpkg.XXXXXX)
trap 'rm -rf "$work"' EXIT
fail() {
	echo "FAIL: $*" >&2
	exit 1
}

(cd "$build" && cpack -G DEB -B "$work/out" >"$work/cpack.log" 2>&1) ||
	{ cat "$work/cpack.log" >&2; fail "cpack"; }
deb=$(ls "$work"/out/handtrack_*.deb)

contents=$(dpkg-deb -c "$deb" | awk '{print $6}')
for f in ./usr/bin/handtrackd ./usr/bin/handtrack \
	./usr/share/handtrack/models/hand_detector.yml.gz \
	./usr/share/handtrack/profiles/profiles.json \
	./usr/share/doc/handtrack/PROTOCOL.md ./usr/share/doc/handtrack/protocol.schema.json \
	./usr/lib/systemd/system/handtrackd.service ./usr/lib/systemd/system/handtrackd.socket \
	./usr/lib/sysusers.d/handtrack.conf ./etc/handtrack/handtrackd.toml \
	./usr/lib/handtrack/file_source.so ./usr/lib/handtrack/libcamera_source.so; do
	grep -qx -- "$f" <<<"$contents" || fail "$f is not in the package"
done
# Nothing from the build or test tree: only the two programs are executables in it.
[[ $(grep -c '^./usr/bin/.' <<<"$contents") == 2 ]] || fail "unexpected programs: $(grep '^./usr/bin/.' <<<"$contents")"

info=$(dpkg-deb -I "$deb")
grep -q '^ Package: handtrack$' <<<"$info" || fail "package name"
grep -q '^ Architecture: ' <<<"$info" || fail "no architecture"
grep -q ' postinst' <<<"$info" || fail "no postinst (the handtrack user)"
# The config file is a conffile (an edited copy survives upgrades), and the unit reads it.
dpkg-deb -e "$deb" "$work/control"
grep -qx /etc/handtrack/handtrackd.toml "$work/control/conffiles" ||
	fail "/etc/handtrack/handtrackd.toml is not a conffile: $(cat "$work/control/conffiles" 2>&1)"
depends=$(sed -n 's/^ Depends: //p' <<<"$info")
for d in libopencv-core libopencv-objdetect libopencv-videoio libcamera libturbojpeg libpng16 \
	opencv-data libstdc++6; do
	grep -q "$d" <<<"$depends" || fail "Depends lacks $d: $depends"
done

# Unpacked (as dpkg would install it, under a root of our own): a profile that exists only in
# the unpacked copy of profiles.json is found, so the installed file is the one read.
dpkg-deb -x "$deb" "$work/root"
profiles="$work/root/usr/share/handtrack/profiles/profiles.json"
python3 - "$profiles" <<'PY'
import json, sys
path = sys.argv[1]
j = json.load(open(path))
j["profiles"]["only-installed"] = dict(j["profiles"]["phone-low"])
json.dump(j, open(path, "w"))
PY
HANDTRACK_PROFILES='' "$work/root/usr/bin/handtrackd" --profile only-installed --source synthetic \
	--frames 3 --fast --socket "$work/d.sock" >"$work/d.log" 2>&1 ||
	{ cat "$work/d.log" >&2; fail "the unpacked handtrackd did not find its own profiles.json"; }
grep -q "3 frames captured" "$work/d.log" || { cat "$work/d.log" >&2; fail "no frames"; }
# The unpacked daemon finds its file-source plugin beside it: the plugin, not the loader, is what
# says the file does not exist.
"$work/root/usr/bin/handtrackd" --source "file:$work/no-such.mp4" --socket "$work/f.sock" \
	>"$work/f.log" 2>&1 && fail "handtrackd started on a file that does not exist"
grep -q "file source: no such file '$work/no-such.mp4'" "$work/f.log" ||
	{ cat "$work/f.log" >&2; fail "the unpacked handtrackd did not load its file-source plugin"; }
# The shipped config file is valid as the installed daemon reads it, and the unit uses it.
"$work/root/usr/bin/handtrackd" --check-config "$work/root/etc/handtrack/handtrackd.toml" \
	>"$work/check.log" 2>&1 || { cat "$work/check.log" >&2; fail "--check-config of the shipped file"; }
grep -q -- '--config /etc/handtrack/handtrackd.toml' \
	"$work/root/usr/lib/systemd/system/handtrackd.service" || fail "the unit does not read the config file"
# The units as systemd reads them, pointed at the unpacked daemon (verify checks the command).
if command -v systemd-analyze >/dev/null; then
	units="$work/units"
	mkdir -p "$units"
	sed "s|/usr/bin/handtrackd|$work/root/usr/bin/handtrackd|" \
		"$work/root/usr/lib/systemd/system/handtrackd.service" >"$units/handtrackd.service"
	cp "$work/root/usr/lib/systemd/system/handtrackd.socket" "$units/"
	(cd "$units" && systemd-analyze verify --man=no handtrackd.socket handtrackd.service) \
		>"$work/verify.log" 2>&1 || { cat "$work/verify.log" >&2; fail "systemd-analyze verify"; }
	[[ ! -s "$work/verify.log" ]] || { cat "$work/verify.log" >&2; fail "systemd-analyze warns"; }
	grep -q '^Type=notify' "$units/handtrackd.service" || fail "not Type=notify"
	grep -q '^SocketMode=0660' "$units/handtrackd.socket" || fail "socket not 0660"
else
	echo "package_test: systemd-analyze is not installed; the units' syntax is not checked" >&2
fi
echo "PASS: $(basename "$deb"): $(wc -l <<<"$contents") entries; Depends: $depends"
