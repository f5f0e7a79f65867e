#!/usr/bin/env python3
"""Writes the example contours of this folder (CSV, the format of
sim_host/include/contour/sim/csv_reference.hpp), at 1 kHz, in the Case 2 workspace of
the Racer3 (centre 0.5, 0, 0.2 m, the tool pointing down), each from rest to rest:

  square.csv   an 80 mm square: sharp corners, rest at each (minimum-jerk edges of 0.6 s)
  figure8.csv  a lemniscate of Gerono 120 x 80 mm: the path crosses itself; the tool
               turns +-0.3 rad about its axis with the path parameter
  helix.csv    two turns of a 40 mm radius helix rising 60 mm (3-D); the tool tilts
               +-0.1 rad

Run: python3 make_contours.py [DIR]  (default: this folder)."""
import math
import os
import sys

RATE = 1000.0
HOLD = 0.1  # s at rest before and after


def min_jerk(tau):
    tau = min(max(tau, 0.0), 1.0)
    return tau ** 3 * (10 - 15 * tau + 6 * tau * tau)


def quat_from_matrix(m):
    t = m[0][0] + m[1][1] + m[2][2]
    if t > 0:
        s = math.sqrt(t + 1.0) * 2
        return (0.25 * s, (m[2][1] - m[1][2]) / s, (m[0][2] - m[2][0]) / s, (m[1][0] - m[0][1]) / s)
    if m[0][0] > m[1][1] and m[0][0] > m[2][2]:
        s = math.sqrt(1.0 + m[0][0] - m[1][1] - m[2][2]) * 2
        return ((m[2][1] - m[1][2]) / s, 0.25 * s, (m[0][1] + m[1][0]) / s, (m[0][2] + m[2][0]) / s)
    if m[1][1] > m[2][2]:
        s = math.sqrt(1.0 + m[1][1] - m[0][0] - m[2][2]) * 2
        return ((m[0][2] - m[2][0]) / s, (m[0][1] + m[1][0]) / s, 0.25 * s, (m[1][2] + m[2][1]) / s)
    s = math.sqrt(1.0 + m[2][2] - m[0][0] - m[1][1]) * 2
    return ((m[1][0] - m[0][1]) / s, (m[0][2] + m[2][0]) / s, (m[1][2] + m[2][1]) / s, 0.25 * s)


def mul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def rot_y(a):
    c, s = math.cos(a), math.sin(a)
    return [[c, 0, s], [0, 1, 0], [-s, 0, c]]


def rot_z(a):
    c, s = math.cos(a), math.sin(a)
    return [[c, -s, 0], [s, c, 0], [0, 0, 1]]


def write(path, duration, pose):
    n = int(round((duration + 2 * HOLD) * RATE)) + 1
    q_prev = None
    with open(path, "w", newline="\n") as f:
        f.write("t,x,y,z,qw,qx,qy,qz\n")
        for k in range(n):
            t = k / RATE
            p, r = pose(min(max(t - HOLD, 0.0), duration))
            q = quat_from_matrix(r)
            if q_prev is not None and sum(a * b for a, b in zip(q, q_prev)) < 0:
                q = tuple(-c for c in q)  # the same hemisphere as the previous sample
            q_prev = q
            f.write("%.4f,%.9f,%.9f,%.9f,%.12f,%.12f,%.12f,%.12f\n" % ((t,) + tuple(p) + q))


def square(t):
    side, edge = 0.08, 0.6
    corners = [(0.54, -0.04), (0.54, 0.04), (0.46, 0.04), (0.46, -0.04), (0.54, -0.04)]
    i = min(int(t / edge), 3)
    s = min_jerk((t - i * edge) / edge)
    (x0, y0), (x1, y1) = corners[i], corners[i + 1]
    return (x0 + s * (x1 - x0), y0 + s * (y1 - y0), 0.2), rot_y(math.pi)


def figure8(t):
    u = 2 * math.pi * min_jerk(t / 2.5)
    p = (0.5 + 0.06 * math.sin(u), 0.04 * math.sin(2 * u), 0.2)
    return p, mul(rot_y(math.pi), rot_z(0.3 * math.sin(u)))


def helix(t):
    u = 4 * math.pi * min_jerk(t / 3.0)
    p = (0.5 + 0.04 * math.cos(u) - 0.04, 0.04 * math.sin(u), 0.17 + 0.06 * u / (4 * math.pi))
    return p, rot_y(math.pi - 0.1 * math.sin(u / 2))


if __name__ == "__main__":
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.dirname(os.path.abspath(__file__))
    write(os.path.join(out, "square.csv"), 4 * 0.6, square)
    write(os.path.join(out, "figure8.csv"), 2.5, figure8)
    write(os.path.join(out, "helix.csv"), 3.0, helix)
