#!/usr/bin/env python3
"""The yardstick of issue 16: a naive pure-Python servo and PI loop, the default job's shape
without the harness.

120 trials (12 gain pairs x 10) of 15 s: a first-order motor (tau = 30 ms) integrating to an
angle, stepped exactly every 0.5 ms as the servo plant is, a 0.5 deg quantised sensor with
Gaussian noise, and a PI at 200 Hz with a clamped output and a 0 -> 90 deg step at 1 s. No
bus, no codec, no grading beyond the overshoot: what a lab would write in an afternoon to
check a controller, and what the harness must beat by a wide margin to be worth its features.

Prints the simulated seconds, the wall seconds and the ratio (simulated / wall).
"""

import math
import random
import sys
import time


def trial(kp, ki, seed):
    rng = random.Random(seed)
    dt, period, duration = 0.0005, 0.005, 15.0
    tau, max_speed = 0.030, 545.0  # s, deg/s at full drive
    alpha = math.exp(-dt / tau)
    angle = speed = 0.0
    integral = u = 0.0
    peak = 0.0
    steps_per_loop = round(period / dt)
    n = round(duration / dt)
    for k in range(n):
        t = k * dt
        if k % steps_per_loop == 0:
            ref = 90.0 if t >= 1.0 else 0.0
            measured = round((angle + rng.gauss(0.0, 0.1)) / 0.5) * 0.5
            e = ref - measured
            integral += e * period
            u = max(-1.0, min(1.0, (kp * e + ki * integral) / 90.0))
        speed = alpha * speed + (1.0 - alpha) * u * max_speed
        angle += speed * dt
        peak = max(peak, angle)
    return peak


def main():
    gains = [(kp, ki) for ki in (0.5, 0.8, 0.2) for kp in (2.0, 1.5, 1.0, 1.2)]
    trials = int(sys.argv[1]) if len(sys.argv) > 1 else 10
    t0 = time.perf_counter()
    for kp, ki in gains:
        for k in range(trials):
            trial(kp, ki, 2014 + k)
    wall = time.perf_counter() - t0
    simulated = len(gains) * trials * 15.0
    print(f"{simulated:.0f} simulated s in {wall:.3f} s wall: {simulated / wall:.0f}x real time")


if __name__ == "__main__":
    main()
