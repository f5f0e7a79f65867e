#!/usr/bin/env python3
"""Line and branch coverage of lib/ and hal/ from the gcov data of the host suite.

Usage: coverage_report.py --build DIR --source DIR [--out FILE]

Runs gcov (JSON intermediate format) over every .gcda file under --build and merges the
records by source line. The library is header-only templates: one source line is compiled
once per instantiation (float and double, each capacity, each translation unit), and gcov
reports each instantiation separately. gcovr 5.2 (Debian 12) keeps the branches of only one
of them per line, so a guard tested in double but also instantiated, unexecuted, in a header
check reads as never taken (e.g. kinematics.hpp:221, 758,776 executions, branches [0, 0]).

Merged here, per source line:
- a line is covered when any instantiation executed it;
- branch k of a line is covered when any instantiation with at least k+1 branches took it;
  the line has as many branches as its instantiation with the most;
- branches on a line whose statement holds no decision of its own (no if, ?:, &&, ||,
  loop, switch, assert, CONTOUR_TRY, std::min/max/clamp): an accessor such as
  Status::ok() `return code_ == StatusCode::ok;` or a constructor. gcov places there the
  branch instructions of the callers' decisions the accessor was inlined into (at -O1,
  442 outcomes on status.hpp:82 alone), most of them a test's CHECK or REQUIRE whose
  failing side cannot run in a passing suite; they are the callers' branches, not the
  line's. They are counted apart, and the figure with them is printed too;
- exception-unwinding branches ("throw") are left out (the library is built without
  exceptions; they come from the host tests' C++), and so are branches on lines that hold
  no statement of their own (braces only: compiler-made destructor and cleanup edges),
  as gcovr's --exclude-throw-branches --exclude-unreachable-branches do.

Prints a table per file with the uncovered lines and branch lines, then the summary
`lines: X% branches: Y%` as its last line. --detail FILE also lists every line with an
untaken branch, its branches in gcov's order as + (taken) and - (never), and its source.
Branch k of different instantiations is matched by its index in gcov's list, which is
exact when the instantiations compile the line alike (the common case) and approximate
where inlining differs between them.
"""
import argparse
import json
import os
import re
import subprocess
import sys
from collections import defaultdict

FILTERS = ("lib/", "hal/")
NO_STATEMENT = re.compile(r"^[\s{}();]*$")
# A decision written in the source: what makes a branch of its own.
DECISION = re.compile(r"\bif\b|\?|&&|\|\||\bwhile\b|\bfor\b|\bswitch\b|\bcase\b|\bassert\b|\bCONTOUR_TRY\b|\bstd::(min|max|clamp)\b")


def gcov_records(gcda):
    """The gcov JSON documents for one .gcda (one per line of gcov's --stdout output)."""
    out = subprocess.run(
        ["gcov", "--json-format", "--stdout", "--branch-probabilities", os.path.basename(gcda)],
        cwd=os.path.dirname(gcda), capture_output=True, text=True, check=False)
    if out.returncode != 0:
        sys.exit(f"coverage_report: gcov failed on {gcda}: {out.stderr.strip()}")
    for text in out.stdout.splitlines():
        text = text.strip()
        if text:
            yield json.loads(text)


def relative(root, path, cwd):
    """path relative to root (a realpath) when it lies under lib/ or hal/, else None."""
    full = os.path.realpath(path if os.path.isabs(path) else os.path.join(cwd, path))
    if not full.startswith(root + os.sep):
        return None
    rel = os.path.relpath(full, root)
    return rel if rel.startswith(FILTERS) else None


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", required=True)
    ap.add_argument("--source", required=True)
    ap.add_argument("--out")
    ap.add_argument("--detail", help="also write every line with an untaken branch: file:line taken/total source")
    args = ap.parse_args()

    gcdas = []
    for dirpath, _, names in os.walk(args.build):
        gcdas += [os.path.join(dirpath, n) for n in names if n.endswith(".gcda")]
    if not gcdas:
        sys.exit(f"coverage_report: no .gcda files under {args.build} (did the suite run?)")

    root = os.path.realpath(args.source)
    line_count = defaultdict(int)                    # (file, line) -> executions
    branch_taken = defaultdict(dict)                 # (file, line) -> {k: taken}
    for gcda in sorted(gcdas):
        for doc in gcov_records(gcda):
            cwd = doc.get("current_working_directory", os.path.dirname(gcda))
            for f in doc.get("files", []):
                rel = relative(root, f["file"], cwd)
                if rel is None:
                    continue
                for ln in f.get("lines", []):
                    key = (rel, ln["line_number"])
                    line_count[key] += ln["count"]
                    kept = [b for b in ln.get("branches", []) if not b.get("throw", False)]
                    taken = branch_taken[key]
                    for k, b in enumerate(kept):
                        taken[k] = taken.get(k, False) or b["count"] > 0

    sources = {}

    def text_of(rel, number):
        if rel not in sources:
            with open(os.path.join(args.source, rel), encoding="utf-8") as fh:
                sources[rel] = fh.read().splitlines()
        lines = sources[rel]
        return lines[number - 1] if 0 < number <= len(lines) else ""

    def code(text):
        return text.split("//", 1)[0].rstrip()

    def ends_statement(text):
        t = code(text).strip()
        return t == "" or t.startswith("#") or t.endswith((";", "{", "}")) or re.search(r"\b(public|private|protected):$", t)

    def statement_of(rel, number):
        """The source of the whole statement line `number` belongs to (a few lines at most)."""
        first = number
        while first > 1 and number - first < 8 and not ends_statement(text_of(rel, first - 1)):
            first -= 1
        last = number
        while last - number < 8 and not ends_statement(text_of(rel, last)):
            last += 1
        return " ".join(code(text_of(rel, n)) for n in range(first, last + 1))

    inlined = {"branches": 0, "branches_hit": 0, "lines": 0}
    detail_rows = []
    per_file = defaultdict(lambda: {"lines": 0, "lines_hit": 0, "branches": 0, "branches_hit": 0,
                                    "missing_lines": [], "missing_branches": []})
    for (rel, number), count in sorted(line_count.items()):
        entry = per_file[rel]
        entry["lines"] += 1
        if count > 0:
            entry["lines_hit"] += 1
        else:
            entry["missing_lines"].append(number)
        taken = branch_taken.get((rel, number), {})
        if not taken or NO_STATEMENT.match(text_of(rel, number)):
            continue
        hit = sum(1 for v in taken.values() if v)
        if not DECISION.search(statement_of(rel, number)):
            # No decision of its own (an accessor, a comparison returned): its branches
            # are the inlined callers' decisions, and not this line's to count.
            inlined["lines"] += 1
            inlined["branches"] += len(taken)
            inlined["branches_hit"] += hit
        else:
            entry["branches"] += len(taken)
            entry["branches_hit"] += hit
            if hit < len(taken):
                entry["missing_branches"].append(number)
                marks = "".join("+" if taken[k] else "-" for k in sorted(taken))
                detail_rows.append(f"{rel}:{number} {hit}/{len(taken)} [{marks}] {text_of(rel, number).strip()}")

    def pct(a, b):
        return 100.0 * a / b if b else 100.0

    def ranges(numbers):
        out, start, prev = [], None, None
        for n in numbers:
            if start is None:
                start = prev = n
            elif n == prev + 1:
                prev = n
            else:
                out.append(f"{start}" if start == prev else f"{start}-{prev}")
                start = prev = n
        if start is not None:
            out.append(f"{start}" if start == prev else f"{start}-{prev}")
        return ",".join(out)

    rows = [f"{'file':42} {'lines':>12} {'branches':>12}  missing lines | lines with an untaken branch"]
    total = {"lines": 0, "lines_hit": 0, "branches": 0, "branches_hit": 0}
    for rel in sorted(per_file):
        e = per_file[rel]
        for k in total:
            total[k] += e[k]
        rows.append(f"{rel:42} {e['lines_hit']:>5}/{e['lines']:<5} {pct(e['lines_hit'], e['lines']):5.1f}% "
                    f"{e['branches_hit']:>4}/{e['branches']:<4} {pct(e['branches_hit'], e['branches']):5.1f}%  "
                    f"{ranges(e['missing_lines'])} | {ranges(e['missing_branches'])}")
    lines_pct = pct(total["lines_hit"], total["lines"])
    branches_pct = pct(total["branches_hit"], total["branches"])
    rows.append(f"{'TOTAL':42} {total['lines_hit']:>5}/{total['lines']:<5} {lines_pct:5.1f}% "
                f"{total['branches_hit']:>4}/{total['branches']:<4} {branches_pct:5.1f}%")
    report = "\n".join(rows)
    if args.out:
        with open(args.out, "w", encoding="utf-8") as fh:
            fh.write(report + "\n")
    if args.detail:
        with open(args.detail, "w", encoding="utf-8") as fh:
            fh.write("\n".join(detail_rows) + "\n")
    print(report)
    all_branches = total["branches"] + inlined["branches"]
    all_hit = total["branches_hit"] + inlined["branches_hit"]
    print(f"left out: {inlined['branches_hit']}/{inlined['branches']} branch outcomes gcov places on "
          f"{inlined['lines']} lines with no decision of their own (inlined accessors: the callers' decisions)")
    print(f"every branch outcome as gcov places it, those included: {all_hit}/{all_branches} "
          f"{pct(all_hit, all_branches):.1f}%")
    print(f"lines: {lines_pct:.1f}% branches: {branches_pct:.1f}%")


if __name__ == "__main__":
    main()
