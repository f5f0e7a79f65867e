#!/usr/bin/env python3
"""Two controllers on one contour over many seeds: is the difference beyond the noise?

One seeded run orders two learning laws by the sequence of encoder counts its noise
produced, so a lead of a few per cent at one pass of one seed says little. This runs
contour_sim for controllers A and B at seeds 1..N (the same seed: the same noise and
disturbance streams for both) and prints, per performance index, the ratio B / A

  * of the index averaged over the passes FROM..last, per seed: its mean over the seeds,
    standard deviation, least and largest value;
  * at the last pass and at pass 10: its mean, and at how many seeds B is the lower.

A mean ratio below 1 by several standard deviations (and below 1 at every seed) is a
difference the noise does not explain. Each run's summary.json is kept under OUT.

  seed_stats.py --sim BIN --case C --out OUT [--seeds N] [--iterations K] [--from P]
                [--controllers A,B] [--jobs J] [contour_sim's learning flags ...]
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

INDEXES = ["eps_p_rms_mm", "eps_p_max_mm", "dphi_rms_mrad", "dtheta_rms_mrad", "dpsi_rms_mrad"]


def main():
    # No abbreviations: --seed and --controller are contour_sim's, not --seeds and --controllers.
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    ap.add_argument("--sim", required=True, help="the contour_sim binary")
    ap.add_argument("--case", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--iterations", type=int, default=30)
    ap.add_argument("--from", dest="first", type=int, default=None,
                    help="first pass of the average (default: a third of the way, 11 of 30)")
    ap.add_argument("--controllers", default="joint-ilc,newton-ilc")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 2)
    args, extra = ap.parse_known_args()
    pair = args.controllers.split(",")
    if args.first is None:
        args.first = args.iterations // 3 + 1
    if len(pair) != 2 or args.seeds < 1 or not (0 <= args.first <= args.iterations):
        sys.exit("seed_stats: --controllers A,B, --seeds >= 1, 0 <= --from <= --iterations")

    def run(job):
        controller, seed = job
        out = os.path.join(args.out, f"{controller}-{seed}")
        cmd = [args.sim, "--case", args.case, "--controller", controller, "--seed", str(seed),
               "--iterations", str(args.iterations), "--out", out, "--no-plots", "--quiet"] + extra
        done = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        if done.returncode != 0:
            sys.exit(f"seed_stats: {' '.join(cmd)} failed:\n{done.stderr}")
        with open(os.path.join(out, "summary.json")) as f:
            passes = json.load(f)["iterations"]
        if [p["iteration"] for p in passes] != list(range(args.iterations + 1)):
            sys.exit(f"seed_stats: {out}/summary.json does not hold passes 0-{args.iterations}")
        return passes

    jobs = [(c, s) for s in range(1, args.seeds + 1) for c in pair]
    with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        runs = dict(zip(jobs, pool.map(run, jobs)))

    a, b = pair
    last = args.iterations

    def figure(value, what):
        if not (isinstance(value, (int, float)) and value >= 0 and value != float("inf")):
            sys.exit(f"seed_stats: {what} is {value}, not a figure")
        return value

    def ratio(num, den, what):
        if not den > 0:
            sys.exit(f"seed_stats: {what}: {b} {num} / {a} {den} is not a ratio of figures")
        return num / den

    print(f"{args.case}: {b} / {a}, seeds 1-{args.seeds}, {last} passes "
          f"(mean over passes {args.first}-{last}; at pass {last}{' and 10' if last > 10 else ''})")
    print(f"{'index':17s} {'mean ratio':>10s} {'sd':>6s} {'least':>6s} {'most':>6s} | "
          f"{'pass ' + str(last):>8s} {'lower':>6s}" + (f" | {'pass 10':>8s} {'lower':>6s}" if last > 10 else ""))
    for idx in INDEXES:
        averaged, at_last, at_10 = [], [], []
        for s in range(1, args.seeds + 1):
            pa, pb = runs[(a, s)], runs[(b, s)]
            for p in pa + pb:
                figure(p[idx], f"{idx} at seed {s}, pass {p['iteration']}")
            ma = statistics.mean(p[idx] for p in pa[args.first:])
            mb = statistics.mean(p[idx] for p in pb[args.first:])
            averaged.append(ratio(mb, ma, f"{idx} averaged at seed {s}"))
            at_last.append(ratio(pb[last][idx], pa[last][idx], f"{idx} at seed {s}, pass {last}"))
            if last > 10:
                at_10.append(ratio(pb[10][idx], pa[10][idx], f"{idx} at seed {s}, pass 10"))
        line = (f"{idx:17s} {statistics.mean(averaged):10.3f} {statistics.pstdev(averaged):6.3f} "
                f"{min(averaged):6.3f} {max(averaged):6.3f} | {statistics.mean(at_last):8.3f} "
                f"{sum(r < 1 for r in at_last):3d}/{args.seeds:<2d}")
        if at_10:
            line += f" | {statistics.mean(at_10):8.3f} {sum(r < 1 for r in at_10):3d}/{args.seeds:<2d}"
        print(line)


if __name__ == "__main__":
    main()
