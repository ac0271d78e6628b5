#!/usr/bin/env bash
# Whole-process timings of the jobs issue 16 names, as medians of 5 runs interleaved in one
# sitting (so a busy moment of this shared machine falls on every variant alike), printed as
# the Markdown table of the README's Performance section.
#
#   scripts/whole-runs.sh [OLD_HILBENCH]
#
# With OLD_HILBENCH (a hilbench binary of an earlier commit), each of its runs is timed beside
# the new one and the ratio is given. The naive pure-Python loop (scripts/naive_servo_pi.py)
# is the yardstick of the default run.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q --locked --bin hilbench >&2
OLD=${1:-}
python3 - "$OLD" <<'PY'
import os, statistics, subprocess, sys, tempfile, time

new = "target/release/hilbench"
old = sys.argv[1] or None
tmp = tempfile.mkdtemp(prefix="hilbench-whole-runs-")
rec = os.path.join(tmp, "r.mcap")
cpm = "harness/cli/benches/data/cpm_10_cycles.toml"

# (label, simulated seconds, argv); argv None: not available in this build
jobs = [
    ("default `hilbench run` (120 trials of 15 s), `--jobs 1`", 1800, [new, "run", "-q", "--jobs", "1"]),
    ("default `hilbench run`, every core (the default)", 1800, [new, "run", "-q"]),
    ("one 15 s servo trial", 15, [new, "run", "-q", "--case", "0", "--trials", "1"]),
    ("the same trial recorded (`--record`, MCAP)", 15, [new, "run", "-q", "--case", "0", "--trials", "1", "--record", rec]),
    ("naive pure-Python servo + PI (scripts/naive_servo_pi.py)", 1800, [sys.executable, "scripts/naive_servo_pi.py"]),
]
if os.path.exists(cpm):
    jobs.append(("10-cycle CPM run (750 °/min, heaviest load, 115 s)", 115, [new, "run", "-q", cpm]))
if old:
    jobs.insert(0, ("default `hilbench run`, before (OLD_HILBENCH)", 1800, [old, "run", "-q"]))
    if os.path.exists(cpm):
        jobs.append(("10-cycle CPM run, before (OLD_HILBENCH)", 115, [old, "run", "-q", cpm]))

times = {label: [] for label, _, _ in jobs}
for _ in range(5):
    for label, _, argv in jobs:
        t0 = time.perf_counter()
        subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        times[label].append(time.perf_counter() - t0)

load = os.getloadavg()[0]
print(f"Medians of 5 whole-process runs, interleaved; load average {load:.2f} at the end.\n")
print("| job | median wall | × real time |")
print("|---|---:|---:|")
med = {}
for label, sim, _ in jobs:
    m = statistics.median(times[label])
    med[label] = m
    print(f"| {label} | {m * 1e3:.0f} ms | {sim / m:,.0f}× |")
d1 = med[jobs[1 if old else 0][0]]
dn = med[jobs[2 if old else 1][0]]
py = med["naive pure-Python servo + PI (scripts/naive_servo_pi.py)"]
print()
print(f"- every core against `--jobs 1`: {d1 / dn:.2f}×")
print(f"- the default run against the naive Python loop: {py / dn:.1f}× faster")
t1 = med["one 15 s servo trial"]
tr = med["the same trial recorded (`--record`, MCAP)"]
print(f"- recording one trial: {tr / t1:.1f}× the unrecorded process")
if old:
    print(f"- the default run against before: {med[jobs[0][0]] / dn:.2f}× faster")
PY
