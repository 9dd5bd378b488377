#!/usr/bin/env python3
"""Client and checks for scripts/vm-test (Python standard library only).

    check.py record SOCKET FILE [--timeout S]       every line the daemon sends, in order
    check.py wait FILE PATTERN [--after N] [--count K] [--timeout S]
    check.py hands FILE --min N                     (a) N HANDS reports, seq increasing
    check.py compare GUEST REFERENCE [--tolerance PX] (b) positions frame by frame
    check.py recover FILE --after N                 (c) lost, then live, then HANDS again

The checks print one PASS or FAIL line (with the reason) and exit 0 or 1.
"""
import argparse
import json
import socket
import sys
import time


def record(args):
    """Connects (waiting for the daemon to create its socket), watches, and appends every line
    to FILE, flushed at once so that the `wait` of another process sees it."""
    deadline = time.monotonic() + args.timeout
    while True:
        sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        try:
            sock.connect(args.socket)
            break
        except OSError as e:
            sock.close()
            if time.monotonic() > deadline:
                sys.exit(f"check.py record: no daemon at {args.socket}: {e.strerror}")
            time.sleep(0.1)
    lines = sock.makefile("r", encoding="utf-8", newline="\n")
    with open(args.file, "a", encoding="utf-8") as out:
        first = lines.readline()
        out.write(first)
        out.flush()
        sock.sendall(b'?WATCH={"enable":true}\n')
        for line in lines:
            out.write(line)
            out.flush()


def read_messages(path):
    messages = []
    try:
        with open(path, encoding="utf-8") as f:
            for line in f:
                line = line.strip()
                if not line:
                    continue
                try:
                    messages.append(json.loads(line))
                except json.JSONDecodeError:
                    messages.append({"class": "?", "raw": line})
    except FileNotFoundError:
        pass
    return messages


def count_lines(path):
    try:
        with open(path, encoding="utf-8") as f:
            return sum(1 for _ in f)
    except FileNotFoundError:
        return 0


def line_matches(line, pattern, klass):
    """PATTERN in LINE, and with --class the line's message is of that class. The class matters:
    a HANDS report says "state":"lost" of a hand, which is not the source being lost."""
    if pattern not in line:
        return False
    if klass is None:
        return True
    try:
        return json.loads(line).get("class") == klass
    except (json.JSONDecodeError, AttributeError):
        return False


def wait(args):
    """Exits 0 once COUNT lines after the first AFTER lines of FILE contain PATTERN (and are
    messages of class CLASS, when given)."""
    deadline = time.monotonic() + args.timeout
    while True:
        try:
            with open(args.file, encoding="utf-8") as f:
                found = sum(1 for i, line in enumerate(f)
                            if i >= args.after and line_matches(line, args.pattern, args.klass))
        except FileNotFoundError:
            found = 0
        if found >= args.count:
            return 0
        if time.monotonic() > deadline:
            print(f"check.py wait: {found} of {args.count} lines with {args.pattern} in "
                  f"{args.file} after line {args.after} within {args.timeout} s")
            return 1
        time.sleep(0.2)


def verdict(name, ok, why):
    print(f"{'PASS' if ok else 'FAIL'}: {name}: {why}")
    return 0 if ok else 1


def hands(args):
    reports = [m for m in read_messages(args.file) if m.get("class") == "HANDS"]
    seqs = [m.get("seq") for m in reports]
    if len(reports) < args.min:
        return verdict(args.name, False, f"{len(reports)} HANDS reports, wanted {args.min}")
    if any(b <= a for a, b in zip(seqs, seqs[1:])):
        return verdict(args.name, False, f"seq not increasing: {seqs}")
    frames = [m.get("frame") for m in reports]
    return verdict(args.name, True, f"{len(reports)} HANDS reports, seq {seqs[0]}..{seqs[-1]}, "
                   f"frames {frames[0]}..{frames[-1]}")


def hand_text(h):
    return f"({h['x']}, {h['y']})" if "x" in h else h.get("state", "?")


def compare(args):
    guest = [m for m in read_messages(args.guest) if m.get("class") == "HANDS"]
    ref = [m for m in read_messages(args.reference) if m.get("class") == "HANDS"]
    if not ref:
        return verdict(args.name, False, f"no reference reports in {args.reference}")
    if len(guest) != len(ref):
        return verdict(args.name, False, f"{len(guest)} reports through V4L2, {len(ref)} from "
                       "the file: run of the same clip")
    bad = []
    worst = 0.0
    for i, (g, r) in enumerate(zip(guest, ref)):
        for side in ("right", "left"):
            gh, rh = g.get(side, {}), r.get(side, {})
            if ("x" in gh) != ("x" in rh):
                bad.append(f"frame {i} {side}: {hand_text(gh)} vs {hand_text(rh)}")
                continue
            if "x" not in gh:
                continue
            d = max(abs(gh["x"] - rh["x"]), abs(gh["y"] - rh["y"]))
            worst = max(worst, d)
            if d > args.tolerance:
                bad.append(f"frame {i} {side}: {hand_text(gh)} vs {hand_text(rh)}")
    if bad:
        return verdict(args.name, False, f"{len(bad)} hand positions differ by more than "
                       f"{args.tolerance} px, first: " + "; ".join(bad[:5]))
    return verdict(args.name, True, f"{len(ref)} frames, right and left within "
                   f"{args.tolerance} px of the file: run (largest difference {worst:.1f} px)")


def recover(args):
    """After line AFTER of the record (the producer was killed there): a SOURCE lost, then a
    SOURCE live after it, then HANDS reports after that."""
    messages = read_messages(args.file)[args.after:]
    lost = next((i for i, m in enumerate(messages)
                 if m.get("class") == "SOURCE" and m.get("state") == "lost"), None)
    if lost is None:
        classes = sorted({m.get("class", "?") for m in messages})
        return verdict(args.name, False, f"no SOURCE lost after the producer was killed "
                       f"({len(messages)} lines since, classes {classes})")
    live = next((i for i, m in enumerate(messages)
                 if i > lost and m.get("class") == "SOURCE" and m.get("state") == "live"), None)
    if live is None:
        return verdict(args.name, False, "SOURCE lost, but no SOURCE live after the producer "
                       "was restarted")
    after = [m for m in messages[live:] if m.get("class") == "HANDS"]
    if len(after) < args.min:
        return verdict(args.name, False, f"SOURCE lost, live, then only {len(after)} HANDS "
                       f"reports (wanted {args.min})")
    between = sum(1 for m in messages[lost:live] if m.get("class") == "HANDS")
    return verdict(args.name, True, f"SOURCE lost, then live, then {len(after)} HANDS reports "
                   f"(frames from {after[0].get('frame')}); {between} HANDS between lost and "
                   "live")


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("record")
    r.add_argument("socket")
    r.add_argument("file")
    r.add_argument("--timeout", type=float, default=120)
    w = sub.add_parser("wait")
    w.add_argument("file")
    w.add_argument("pattern")
    w.add_argument("--after", type=int, default=0)
    w.add_argument("--count", type=int, default=1)
    w.add_argument("--class", dest="klass", default=None)
    w.add_argument("--timeout", type=float, default=60)
    c = sub.add_parser("count")
    c.add_argument("file")
    h = sub.add_parser("hands")
    h.add_argument("file")
    h.add_argument("--min", type=int, default=5)
    h.add_argument("--name", default="(a) vivid")
    m = sub.add_parser("compare")
    m.add_argument("guest")
    m.add_argument("reference")
    m.add_argument("--tolerance", type=float, default=2.0)
    m.add_argument("--name", default="(b) v4l2loopback")
    v = sub.add_parser("recover")
    v.add_argument("file")
    v.add_argument("--after", type=int, default=0)
    v.add_argument("--min", type=int, default=3)
    v.add_argument("--name", default="(c) lost and live")
    args = p.parse_args()
    if args.command == "record":
        return record(args)
    if args.command == "wait":
        return wait(args)
    if args.command == "count":
        print(count_lines(args.file))
        return 0
    return {"hands": hands, "compare": compare, "recover": recover}[args.command](args)


if __name__ == "__main__":
    sys.exit(main())
