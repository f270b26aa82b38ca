#!/usr/bin/env python3
"""Writes the measured-log fixtures of issue 12 in the shapes real labs record (our own
synthetic numbers, no one else's data). Run from this directory; deterministic."""
import math
import random

rng = random.Random(12)


def omni3_rows(n):
    """A three-omni-wheel robot driving forward, sideways and turning, ~30 Hz, ms clock."""
    rows = []
    t = 0.0
    ticks = [0.0, 0.0, 0.0]
    for k in range(n):
        ts = t / 1000.0
        vx = 0.2 * math.sin(0.5 * ts) if ts > 1.0 else 0.0
        vy = 0.1 * math.cos(0.3 * ts) if ts > 1.0 else 0.0
        w = 0.5 * math.sin(0.2 * ts) if ts > 1.0 else 0.0
        # Wheel rates (motor side, gear 19) of a kiwi ring at 0.15 m, r = 0.03 m.
        sets = []
        for i in range(3):
            th = math.radians(90 + 120 * i)
            rate = (-math.sin(th) * vx + math.cos(th) * vy + 0.15 * w) / 0.03 * 19
            sets.append(rate)
        speeds = [s + rng.gauss(0, 0.5) for s in sets]
        for i in range(3):
            ticks[i] += speeds[i] * 0.0334 * 512 / (2 * math.pi)
        currents = [abs(0.02 * s) + 0.05 + abs(rng.gauss(0, 0.01)) for s in sets]
        rows.append([f"{t:.1f}", f"{vx:.4f}", f"{vy:.4f}", f"{w:.4f}"]
                    + [f"{s:.3f}" for s in sets] + [f"{s:.3f}" for s in speeds]
                    + [str(int(x)) for x in ticks]
                    + [str(320 + int(100 * vx * ts)), str(240 + int(100 * vy * ts)),
                       f"{math.degrees(0.1 * ts):.2f}"]
                    + [f"{c:.3f}" for c in currents])
        t += 33.4 if k % 3 else 33.3
    return rows


LONG = ["time", "x set speed", "y set speed", "rotation set speed",
        "1st motor set speed", "2nd motor set speed", "3rd motor set speed",
        "1st motor speed", "2nd motor speed", "3rd motor speed",
        "1st motor ticks", "2nd motor ticks", "3rd motor ticks",
        "camera x", "camera y", "heading",
        "1st motor current", "2nd motor current", "3rd motor current"]
UNITS = ["ms", "m/s", "m/s", "rad/s", "rad/s", "rad/s", "rad/s", "rad/s", "rad/s", "rad/s",
         "ticks", "ticks", "ticks", "pix", "pix", "deg", "A", "A", "A"]
SHORT = ["t", "xsetspeed", "ysetspeed", "setvel", "m1setspeed", "m2setspeed", "m3setspeed",
         "m1speed", "m2speed", "m3speed", "m1ticks", "m2ticks", "m3ticks",
         "camx", "camy", "angle", "m1cur", "m2cur", "m3cur"]

rows = omni3_rows(300)
with open("omni3-three-header-rows.csv", "w", newline="") as f:
    for line in [LONG, UNITS, SHORT] + rows:
        f.write(";".join(line) + ";\r\n")
with open("omni3-short-names-ms-no-unit.csv", "w", newline="") as f:
    for line in [SHORT] + rows:
        f.write(",".join(line) + "\n")

# A skid-steer field robot: one motor per side, ~6 Hz, epoch-like seconds, |I| only.
with open("skid-curL-curR-epoch.csv", "w", newline="") as f:
    f.write("time,curL,curR,velL,velR\n")
    t = 1718000000.0
    for k in range(3600):
        s = k / 6.0
        v = 0.6 * math.sin(0.05 * s)  # forward and backward
        w = 0.3 * math.sin(0.11 * s)
        vl, vr = v - 0.25 * w, v + 0.25 * w
        il = abs(3.0 * vl) + 0.4 + abs(rng.gauss(0, 0.05))
        ir = abs(3.0 * vr) + 0.4 + abs(rng.gauss(0, 0.05))
        f.write(f"{t:.3f},{il:.3f},{ir:.3f},{vl:.3f},{vr:.3f}\n")
        t += 1 / 6.0 + rng.uniform(-0.004, 0.004)
