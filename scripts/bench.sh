#!/usr/bin/env bash
# Runs the criterion benches and prints their medians as the Markdown table of the README's
# "Performance" section. Usage: scripts/bench.sh [extra criterion args]
# The machine should be otherwise idle: medians on a busy 2-core machine are not comparable.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo bench -p hilbench-plants -p hilbench-engine -p hilbench-dut -p hilbench-cli -- "$@" >&2
cargo build --release -q --bin hilbench >&2
python3 - <<'PY'
import json, pathlib

# (criterion directory, what it measures, elements per iteration, unit, simulated seconds)
rows = [
    ("plant_servo/step_with_sensor_chain_100000", "servo plant step with its sensor chain", 100_000, "steps/s", None),
    ("plant_cpm/step_with_sensor_chain_100000", "cpm plant step with its sensor chain", 100_000, "steps/s", None),
    ("plant_elbow/step_with_sensor_chain_100000", "elbow plant step with its sensor chain", 100_000, "steps/s", None),
    ("socketcand/round_trip/1", "socketcand loopback round trip (1 frame + sync, 1 frame + ack)", None, None, None),
    ("socketcand/throughput/1000", "socketcand throughput (2002 frames a tick)", 2002, "frames/s", None),
    ("bus_route/encode_arbitrate_decode_20000", "bus: encode, arbitrate (exact stuffed length), decode", 20_000, "frames/s", None),
    ("scenario_servo_step/trial_15s", "whole 15 s servo step trial (bus, codec, controller)", None, None, 15.0),
    ("scenario_servo_step/trial_recorded_mcap_candump_15s", "the same trial recorded to MCAP + candump", None, None, 15.0),
    ("scenario_cpm_10_cycles/run_115s", "a 10-cycle CPM run (harness/cli/benches/data/cpm_10_cycles.toml)", None, None, 115.0),
]
base = pathlib.Path("target/criterion")
print("| bench | median | rate |")
print("|---|---|---|")
medians = {}
for d, what, n, unit, sim_s in rows:
    f = base / d / "new" / "estimates.json"
    if not f.exists():
        print(f"| {what} | (not run) | |")
        continue
    m = json.loads(f.read_text())["median"]["point_estimate"] * 1e-9  # seconds
    medians[d] = m
    if n:
        rate = f"{n / m / 1e6:.1f} M {unit}"
    elif sim_s:
        rate = f"{sim_s / m:,.0f}× real time"
    else:
        rate = ""
    print(f"| {what} | {m * 1e3:.3f} ms | {rate} |")
import subprocess, time
t0 = time.time()
subprocess.run(["target/release/hilbench", "tables", "-q", "--out", "target/bench-tables"],
               capture_output=True, check=True)
print(f"| the whole 000 Appendix B matrix (hilbench tables, 2 jobs) | {time.time() - t0:.2f} s wall | |")
# The CPM's 10-cycle run as a whole process (parse, compose, run, grade, report): median of 5.
walls = []
for _ in range(5):
    t0 = time.time()
    subprocess.run(["target/release/hilbench", "run", "-q", "harness/cli/benches/data/cpm_10_cycles.toml"],
                   capture_output=True, check=True)
    walls.append(time.time() - t0)
cpm_wall = sorted(walls)[2]
print(f"| a 10-cycle CPM run (hilbench run, 115 s, median of 5) | {cpm_wall:.3f} s wall | {115.0 / cpm_wall:,.0f}× real time |")
a = medians.get("scenario_servo_step/trial_15s")
b = medians.get("scenario_servo_step/trial_recorded_mcap_candump_15s")
if a and b:
    print(f"\nRecording costs {b / a:.1f}× the unrecorded trial.")
# Command-to-motion latency through each backend, from real runs' results: the controller's
# send (for an external controller in real time, its frame's arrival at the harness) to the
# moment the command acts on the physics, through the bus and the plant's actuator chain.
import os, socket, sys

def run_json(args, client=None):
    """hilbench run ... --json -, with an optional socketcand client started alongside."""
    proc = None
    if client:
        proc = subprocess.Popen(
            [sys.executable, "-c",
             "import subprocess, sys, time\n"
             "for _ in range(100):\n"
             "    if subprocess.run([sys.executable] + sys.argv[1:]).returncode == 0: sys.exit(0)\n"
             "    time.sleep(0.1)\n"
             "sys.exit(1)"] + client,
            stderr=subprocess.DEVNULL)
    out = subprocess.run(["target/release/hilbench", "run", "-q", *args, "--json", "-"],
                         capture_output=True, text=True)
    if proc:
        proc.wait()
    return json.loads(out.stdout)["cases"][0]["trials"][0]["bus"]

def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]

def row(backend, chain, bus):
    b, m = bus.get("command_latency"), bus.get("command_to_motion")
    if not (b and m):
        print(f"| {backend} | {chain} | (no figure) | |")
        return
    print(f"| {backend} | {chain} | {b['p50_us']:.0f} / {b['p99_us']:.0f} µs | "
          f"{m['p50_us'] / 1e3:.2f} / {m['p95_us'] / 1e3:.2f} / {m['p99_us'] / 1e3:.2f} ms |")

servo = ["scenarios/servo/step.toml", "--case", "8", "--trials", "1"]
pi = ["dut-adapters/python/servo_pi_socketcand.py", "2.0", "0.2"]
print("\n| backend | plant and actuator chain | command over the bus p50 / p99 | command to motion p50 / p95 / p99 |")
print("|---|---|---|---|")
row("in-process, virtual time", "servo: 20 ms PWM frame (003)", run_json(servo))
row("in-process, virtual time", "elbow: 70 ms drive delay (000)",
    run_json(["scenarios/elbow/table5_ps_m90.toml", "--trials", "1"]))
row("in-process, virtual time", "CPM: NI drive, next 62.5 µs step (002)",
    run_json(["scenarios/cpm/tuned_750.toml", "--case", "0", "--trials", "1"]))
port = str(free_port())
row("socketcand lockstep (python-can PI), virtual time", "servo",
    run_json([*servo, "--dut", f"socketcand:127.0.0.1:{port}"], pi + ["--port", port]))
port = str(free_port())
row("socketcand real time (python-can PI, 250 µs poll)", "servo",
    run_json([*servo, "--dut", f"socketcand:127.0.0.1:{port}", "--realtime"],
             pi + ["--realtime", "--port", port]))
# SocketCAN needs a kernel with vcan: scripts/vmcan-test.sh boots one in qemu (skip: NO_VM=1).
if os.environ.get("NO_VM") != "1":
    vm = subprocess.run(["scripts/vmcan-test.sh"], capture_output=True, text=True)
    lines = {}
    for line in vm.stdout.splitlines():
        if line.startswith("latency: "):
            what, _, rest = line[len("latency: "):].partition(": ")
            w = rest.split()
            lines[what] = {"n": int(w[1]), "p50_us": float(w[3]), "p95_us": float(w[5]),
                           "p99_us": float(w[7]), "max_us": float(w[9])}
    if "command to motion" in lines:
        row("SocketCAN vcan0 in a VM, real time (Rust PI, 250 µs poll)",
            "servo: the VM test's 3 s step, Kp = 2, Ki = 0.5",
            {"command_latency": lines.get("command over the bus"),
             "command_to_motion": lines["command to motion"]})
    else:
        print("| SocketCAN vcan0 in a VM | servo | (the VM test gave no figure) | |")
print()
PY
