#!/usr/bin/env python3
"""Writes isotonic_contraction.csv: a synthetic stand-in for the angle trace of 003 section 4.2.4.

The thesis drove the servo with an angle derived from an electro-optical recording of an isotonic
biceps contraction (Chianura & Giardini 2010), offset, low-pass filtered, inverted, cut to one
peak of 300 samples and scaled linearly so that its peak is 120 deg (003 Table 2, Figures 22-24).
That recording is not public, so this script makes a trace of the same character, deterministic
and dependency-free:

- 300 samples at 50 Hz (6 s), plus 2 s of rest at the end so the run can settle;
- rest at 5 deg for 0.6 s (not 0: 003's 0 deg is the potentiometer's electrical end, below which
  the reading clips and undershoot is invisible to the controller); flexion to 120 deg along a minimum-jerk profile over 1.2 s (the smooth
  bell of a voluntary reach, Flash & Hogan 1985);
- a 1.2 s hold near the peak: a dip of up to 1.5 deg carrying a 0.4 deg, 3.1 Hz physiological
  tremor, zero at both ends and never above 120 deg;
- extension back to 5 deg along a minimum-jerk profile over 1.8 s (release is slower than the
  contraction), then rest.

Run from this directory: python3 make_isotonic_trace.py  (rewrites the CSV byte for byte).
"""
import math

RATE_HZ = 50.0
N = 400  # 300 samples of contraction + 100 of rest
PEAK = 120.0
REST = 5.0  # above the potentiometer's electrical end at 0 deg, where the reading clips


def min_jerk(s):
    s = min(max(s, 0.0), 1.0)
    return s**3 * (10 - 15 * s + 6 * s * s)


def angle(t):
    t_rise, d_rise = 0.6, 1.2
    t_hold, d_hold = t_rise + d_rise, 1.2
    t_fall, d_fall = t_hold + d_hold, 1.8
    if t < t_rise:
        return REST
    if t < t_hold:
        return REST + (PEAK - REST) * min_jerk((t - t_rise) / d_rise)
    if t < t_fall:
        # A dip of up to 1.5 deg with a 3.1 Hz tremor on it, zero at both ends, never above PEAK.
        tau = t - t_hold
        envelope = math.sin(math.pi * tau / d_hold)
        return PEAK - envelope * (1.5 - 0.4 * math.sin(2 * math.pi * 3.1 * tau))
    return PEAK - (PEAK - REST) * min_jerk((t - t_fall) / d_fall)


with open("isotonic_contraction.csv", "w", newline="\n") as f:
    f.write("t_s,angle_deg\n")
    for k in range(N):
        t = k / RATE_HZ
        f.write(f"{t:.2f},{angle(t):.4f}\n")
