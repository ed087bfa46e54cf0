#!/usr/bin/env python3
"""Instructions per call by source line of our code, through inlining.

The simulation kernel is one inlined function (pulp's dispatch), so
callgrind's per-function view shows a single `pulp::...::vectorize::imp`
and its per-line view spreads the kernel over core's and nalgebra's
files. This script reads a callgrind profile taken with
`--dump-instr=yes`, asks `addr2line -i` for the inline chain of every
instruction address, and counts each instruction at the innermost frame
in a file of ours that contains `--file` (default `kernel.rs`), or at
the innermost frame in `crates/dasfa-core/src/` with `--file ''`.

    valgrind --tool=callgrind --toggle-collect='*time_rhs*' --dump-instr=yes \\
        --callgrind-out-file=cg.out ./target/release/slew_bench --rhs-only --calls 20000
    python3 benches/callgrind_lines.py cg.out ./target/release/slew_bench --calls 20000

Prints the total per call (the binary's own instructions: libc's memcpy
and the like are not counted) and the heaviest lines, with their text.
Needs binutils' addr2line and a build with line tables (the release
profile has `debug = "line-tables-only"`).
"""

import argparse
import collections
import os
import re
import subprocess
import sys


def self_costs(path, binary):
    """Self instruction counts per address of `binary` in a callgrind file."""
    names = {}
    cost = collections.Counter()
    ob = None
    addr = 0
    after_calls = False
    base = os.path.basename(binary)
    with open(path) as f:
        for line in f:
            line = line.rstrip("\n")
            m = re.match(r"c?ob=\((\d+)\)(?: (.*))?", line)
            if m:
                if m.group(2):
                    names[m.group(1)] = m.group(2)
                if line.startswith("ob="):
                    ob = names.get(m.group(1), "")
                continue
            if line.startswith("calls="):
                after_calls = True  # the next cost line is the call's inclusive cost
                continue
            if not line or line[0] not in "+-*0":
                continue
            parts = line.split()
            a = parts[0]
            if a.startswith("0x"):
                addr = int(a, 16)
            elif a[0] == "+":
                addr += int(a[1:])
            elif a[0] == "-":
                addr -= int(a[1:])
            if after_calls:
                after_calls = False
                continue
            if len(parts) >= 3 and ob and os.path.basename(ob) == base:
                cost[addr] += int(parts[2])
    return cost


def inline_chains(binary, addrs):
    """`addr2line -i` for every address: [(function, file:line), ...] innermost first."""
    out = subprocess.run(
        ["addr2line", "-i", "-f", "-C", "-a", "-e", binary] + [hex(a) for a in addrs],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.splitlines()
    chains, cur, i = {}, None, 0
    while i < len(out):
        if out[i].startswith("0x"):
            cur = int(out[i], 16)
            chains[cur] = []
            i += 1
            continue
        chains[cur].append((out[i], out[i + 1] if i + 1 < len(out) else "??"))
        i += 2
    return chains


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("profile", help="callgrind output file (taken with --dump-instr=yes)")
    ap.add_argument("binary", help="the profiled binary")
    ap.add_argument("--calls", type=float, default=1.0, help="divide the counts by this")
    ap.add_argument("--file", default="kernel.rs", help="count at our innermost frame in this file")
    ap.add_argument("--top", type=int, default=40, help="lines to print")
    args = ap.parse_args()
    cost = self_costs(args.profile, args.binary)
    if not cost:
        sys.exit(f"{args.profile}: no instructions of {args.binary} (was it the profiled binary?)")
    chains = inline_chains(args.binary, sorted(cost))
    ours = "dasfa-core/src/"
    by_line = collections.Counter()
    for a, c in cost.items():
        loc = next(
            (loc for _, loc in chains.get(a, []) if ours in loc and args.file in loc),
            "(outside)",
        )
        by_line[re.sub(r" \(discriminator \d+\)", "", loc)] += c
    print(f"total per call: {sum(cost.values()) / args.calls:.0f} instructions")
    sources = {}
    for loc, c in by_line.most_common(args.top):
        text = ""
        m = re.match(r"(.*):(\d+)$", loc)
        if m and os.path.exists(m.group(1)):
            lines = sources.setdefault(m.group(1), open(m.group(1)).read().splitlines())
            text = lines[int(m.group(2)) - 1].strip()[:90] if int(m.group(2)) <= len(lines) else ""
        short = loc.split(ours)[-1]
        print(f"{c / args.calls:8.0f}  {short:40s} {text}")


if __name__ == "__main__":
    main()
