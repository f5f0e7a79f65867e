#!/usr/bin/env python3
"""sim_host/tools/seed_stats.py against figures whose statistics are known by hand.

A stand-in for contour_sim writes summary.json with, at every pass p and seed s,
  controller A: index = 2 (every index),  controller B: index = 2 (0.9 + 0.01 s) at the
  passes from 3 on, and 2 (1.5 - 0.01 s) before them,
so over seeds 1-4 the ratio B / A averaged over passes 3..6 is 0.9 + 0.01 s per seed:
mean 0.925, population standard deviation 0.01 sqrt(1.25) = 0.011, least 0.910, most
0.940, B lower at all 4 seeds at the last pass; at pass 10 of a 12-pass run the same.
Averaging a 12-pass run from pass 0 mixes in the early passes: per seed
(3 (1.5 - 0.01 s) + 10 (0.9 + 0.01 s)) / 13 = (13.5 + 0.07 s) / 13, mean 1.052.
Then the default --from with a flag passed on to contour_sim, and the refusals: a run
that fails and a figure of 0 each end the tool with status 1 and a message naming them.
Exits 1 on the first figure that differs.
"""
import os
import subprocess
import sys
import tempfile

FAKE = r'''#!/usr/bin/env python3
import json, os, sys
a = dict(zip(sys.argv[1::2], sys.argv[2::2]))
n, s, c = int(a["--iterations"]), int(a["--seed"]), a["--controller"]
mode = a.get("--mode", "")
if mode == "fail":
    sys.exit("the stand-in failed as asked")
def value(p):
    if c == "joint-ilc":
        return 0.0 if mode == "zero" and s == 2 else 2.0
    return 2 * (0.9 + 0.01 * s) if p >= 3 else 2 * (1.5 - 0.01 * s)
keys = ["eps_p_rms_mm", "eps_p_max_mm", "dphi_rms_mrad", "dtheta_rms_mrad", "dpsi_rms_mrad"]
os.makedirs(a["--out"], exist_ok=True)
with open(os.path.join(a["--out"], "summary.json"), "w") as f:
    json.dump({"iterations": [dict({"iteration": p}, **{k: value(p) for k in keys}) for p in range(n + 1)]}, f)
'''


def run(tool, fake, out, *args, status=0):
    done = subprocess.run([sys.executable, tool, "--sim", fake, "--case", "astroid", "--out", out, "--seeds", "4",
                           "--jobs", "2", *args], capture_output=True, text=True)
    if done.returncode != status:
        sys.exit(f"seed_stats exited {done.returncode}, expected {status}: {done.stderr}")
    if status != 0:
        return done.stderr, {}
    rows = {}
    for line in done.stdout.splitlines():
        parts = line.replace("|", " ").split()
        if parts and parts[0].endswith(("_mm", "_mrad")):
            rows[parts[0]] = parts[1:]
    return done.stdout, rows


def expect(rows, column, want, what):
    for index, cells in rows.items():
        if cells[column] != want:
            sys.exit(f"{what}, {index}: printed {cells[column]}, expected {want}")


def main():
    tool = sys.argv[1]
    with tempfile.TemporaryDirectory() as tmp:
        fake = os.path.join(tmp, "fake_sim")
        with open(fake, "w") as f:
            f.write(FAKE)
        os.chmod(fake, 0o755)
        text, rows = run(tool, fake, os.path.join(tmp, "a"), "--iterations", "6", "--from", "3")
        print(text)
        if len(rows) != 5:
            sys.exit(f"expected 5 index rows, got {len(rows)}")
        for column, want, what in [(0, "0.925", "mean ratio"), (1, "0.011", "standard deviation"),
                                   (2, "0.910", "least"), (3, "0.940", "most"), (4, "0.925", "last pass"),
                                   (5, "4/4", "lower at the last pass")]:
            expect(rows, column, want, what)
        text, rows = run(tool, fake, os.path.join(tmp, "b"), "--iterations", "12", "--from", "0")
        print(text)
        expect(rows, 0, f"{sum((13.5 + 0.07 * s) / 13 for s in range(1, 5)) / 4:.3f}", "mean ratio from pass 0")
        expect(rows, 6, "0.925", "pass 10")
        expect(rows, 7, "4/4", "lower at pass 10")
        # The default --from (a third of the way: pass 3 of 6) and an unknown flag passed on.
        text, rows = run(tool, fake, os.path.join(tmp, "c"), "--iterations", "6", "--mode", "none")
        expect(rows, 0, "0.925", "mean ratio, default --from")
        # A failing run, and a figure of 0 (no ratio): exit 1, naming the run or the figure.
        err, _ = run(tool, fake, os.path.join(tmp, "d"), "--iterations", "6", "--mode", "fail", status=1)
        if "failed as asked" not in err:
            sys.exit(f"a failing run's message was not passed on: {err}")
        err, _ = run(tool, fake, os.path.join(tmp, "e"), "--iterations", "6", "--mode", "zero", status=1)
        if "seed 2" not in err:
            sys.exit(f"a zero figure was not named: {err}")
    print("seed_stats: every figure as derived by hand")


if __name__ == "__main__":
    main()
