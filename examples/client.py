#!/usr/bin/env python3
"""Print handtrackd's hand reports, like `handtrack watch`, with the standard library only.

    examples/client.py [--socket PATH] [--count N] [--json]

The protocol is docs/PROTOCOL.md: one JSON object per line; the daemon greets with VERSION,
and streams one HANDS line per tracked frame after ?WATCH={"enable":true}.
"""
import argparse
import json
import os
import socket
import sys


def default_socket():
    if os.geteuid() == 0:
        return "/run/handtrack/handtrack.sock"
    runtime = os.environ.get("XDG_RUNTIME_DIR")
    return os.path.join(runtime, "handtrack.sock") if runtime else None


def hand_text(letter, hand):
    if "x" not in hand:
        return f"{letter} {hand['state']:<8}"
    return f"{letter} {hand['state']:<8} ({hand['x']:6.1f}, {hand['y']:6.1f}) {hand['confidence']:.2f}"


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--socket", default=default_socket(), help="the daemon's socket")
    parser.add_argument("--count", type=int, default=0, help="stop after N reports (0: never)")
    parser.add_argument("--json", action="store_true", help="print the raw JSON lines")
    args = parser.parse_args()
    if not args.socket:
        parser.error("XDG_RUNTIME_DIR is not set: pass --socket PATH")

    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as sock:
        try:
            sock.connect(args.socket)
        except OSError as e:
            sys.exit(f"client.py: cannot connect to {args.socket}: {e.strerror}")
        lines = sock.makefile("r", encoding="utf-8", newline="\n")
        hello = json.loads(lines.readline())
        if hello.get("class") != "VERSION" or hello.get("proto_major") != 1:
            sys.exit(f"client.py: expected protocol 1, got {hello}")
        sock.sendall(b'?WATCH={"enable":true}\n')
        reports = 0
        for line in lines:
            message = json.loads(line)
            if message["class"] == "ERROR":
                print(f"client.py: daemon: {message['message']}", file=sys.stderr)
                continue
            if message["class"] != "HANDS":
                continue  # newer minor versions may add classes
            reports += 1
            if args.json:
                print(line, end="")
            else:
                print(f"frame {message['frame']:6d}  {hand_text('R', message['right'])}  "
                      f"{hand_text('L', message['left'])}", flush=True)
            if args.count and reports >= args.count:
                return
        print(f"client.py: the daemon closed the connection after {reports} reports",
              file=sys.stderr)


if __name__ == "__main__":
    main()
