# shellcheck shell=bash
# What scripts/vm-test (x86-64) and scripts/board-test (aarch64) share: booting the VM of
# scripts/vm/build on a command, the host's reference run, PASS/FAIL counting, and the shell
# functions the guest's command is made of. Sourced; the caller sets RUN (the run folder, the
# guest's writable share), timeout_s, and VM_QEMU (the qemu command line up to the shares and
# the kernel command line, which vm_boot adds).

# Boots the VM on $RUN/cmd (and $RUN/modules); the guest's serial console goes to
# $RUN/console.log (and to stdout with tee=1). Returns the command's status, 124 on timeout,
# 125 when the guest never ran it.
vm_boot() { # args: tee(0|1) [extra kernel arguments]
	local show=$1 extra=${2:-} status=0
	rm -f "$RUN/rc" "$RUN/log"
	local qemu=(timeout --kill-after=10 "$timeout_s" "${VM_QEMU[@]}" -nographic -no-reboot -nic none
		-append "$VM_CONSOLE panic=-1 quiet loglevel=3 htout=$RUN${extra:+ $extra}"
		-virtfs "local,path=$VM_ROOT_SHARE,mount_tag=hostroot,readonly=on,multidevs=remap,security_model=none"
		-virtfs "local,path=$RUN,mount_tag=out,security_model=none"
		"${VM_SHARES[@]}")
	if ((show)); then
		"${qemu[@]}" </dev/null 2>&1 | tee "$RUN/console.log" | grep -v '^vm-init: ' || status=${PIPESTATUS[0]}
	else
		"${qemu[@]}" </dev/null >"$RUN/console.log" 2>&1 || status=$?
	fi
	if ((status == 124 || status == 137)); then
		echo "${0##*/}: the VM did not finish within $timeout_s s (console: $RUN/console.log)" >&2
		return 124
	fi
	[[ -f "$RUN/rc" ]] || { echo "${0##*/}: the guest never ran the command; console:" >&2; tail -30 "$RUN/console.log" >&2; return 125; }
	return "$(cat "$RUN/rc")"
}
# Defaults for the x86 guest: the host's own root, its first serial port.
VM_ROOT_SHARE=/
VM_CONSOLE=console=ttyS0
VM_SHARES=()

failures=0
result() { # args: check output line(s); counts FAILs
	echo "$1"
	[[ "$1" != *FAIL* ]] || failures=$((failures + 1))
}

# The reference for the loopback check: the clip through the file: source on the host, every
# frame, its reports into $RUN/ref.jsonl. The binaries may be the guest's, under qemu-user.
reference_run() { # args: clip [command prefix, e.g. the qemu-user emulator]
	local clip=$1 sock="$RUN/ref.sock" pid
	shift
	"$@" "$BIN/handtrackd" --socket "$sock" --source "file:$clip" --fast --no-drop --wait-clients 1 \
		2>"$RUN/ref.daemon.log" &
	pid=$!
	for _ in $(seq 1200); do [[ -S "$sock" ]] && break; sleep 0.05; done
	"$@" "$BIN/handtrack" watch --socket "$sock" --json >"$RUN/ref.jsonl" 2>"$RUN/ref.watch.log" || true
	wait "$pid" || echo "${0##*/}: the reference handtrackd exited with $? (log: $RUN/ref.daemon.log)"
	echo "${0##*/}: reference: $(grep -c '"class":"HANDS"' "$RUN/ref.jsonl") reports of ${clip##*/} from file:"
}

# ---- functions of the guest's command (printed into it by guest_functions) ----
# They run under bash (x86) or the initramfs' busybox sh (aarch64), so only what both have.
say() { echo "guest: $(date +%T) $*"; }
dev_named() { # args: text in the sysfs name; prints /dev/videoN
	local d
	for d in /sys/class/video4linux/video*; do
		grep -q "$1" "$d/name" 2>/dev/null && { echo "/dev/${d##*/}"; return 0; }
	done
	return 1
}
wait_socket() { # args: socket pid; 0 once the socket exists, 1 if the process died first
	for _ in $(seq 3000); do
		[[ -S "$1" ]] && return 0
		kill -0 "$2" 2>/dev/null || return 1
		sleep 0.1
	done
	return 1
}
wait_text() { # args: file text pid; 0 once the file has the text, 1 if the process died first
	for _ in $(seq 3000); do
		grep -q "$2" "$1" 2>/dev/null && return 0
		kill -0 "$3" 2>/dev/null || return 1
		sleep 0.1
	done
	return 1
}
stop() { # args: pid name; SIGTERM, then its exit status into $OUT/name.rc
	kill -TERM "$1" 2>/dev/null
	local rc=0
	wait "$1" || rc=$?
	echo "$rc" >"$OUT/$2.rc"
}
# The producer writes the clip into the loopback device one frame per report (pid $f, log
# $OUT/b.feed.log, reports $OUT/b.jsonl); once it has negotiated the size, handtrackd reads the
# device (pid $d, log $OUT/b.daemon.log). 1 if the producer failed before its first frame.
lockstep_start() { # args: clip device socket
	say "(b) producer in lockstep into $2"
	"$BIN/handtrack_v4l2_feed" --clip "$1" --device "$2" --lockstep "$3" \
		--reports "$OUT/b.jsonl" --timeout "${FEED_TIMEOUT:-180}" 2>"$OUT/b.feed.log" &
	f=$!
	if ! wait_text "$OUT/b.feed.log" "first frame written" "$f"; then
		say "(b) the producer failed: $(tail -1 "$OUT/b.feed.log")"
		return 1
	fi
	local size source
	size=$(sed -n 's/.* BGR3 \([0-9]*x[0-9]*\), first frame written.*/\1/p' "$OUT/b.feed.log")
	source="v4l2:$2?format=BGR3&size=$size"
	say "(b) handtrackd --source $source"
	"$BIN/handtrackd" --socket "$3" --source "$source" >"$OUT/b.daemon.log" 2>&1 &
	d=$!
	wait_socket "$3" "$d" || say "(b) the daemon exited before creating its socket"
}
guest_functions() {
	declare -f say dev_named wait_socket wait_text stop lockstep_start
}
