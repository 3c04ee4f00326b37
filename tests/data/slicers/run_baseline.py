#!/usr/bin/env python3
"""Plan every fixture with a pwm-plan binary, one at a time, and write the table of
BASELINE.md (exit code, wall and CPU time, the first lines of the error). Python 3 stdlib only.

    python3 run_baseline.py [--bin /usr/local/bin/pwm-plan-baseline] [--timeout 300]
                            [--json baseline.json] [--md BASELINE-table.md] [FILE ...]

Each file is planned as a user would: `BIN FILE -o TMP.csv --report TMP.json` (G-code), with
`--layers 10` for SVG drawings, under `timeout`; the outputs go to a scratch directory and are
deleted. Wall time is measured around the run; CPU time is the child's user + system time
(the machine is shared: the wall time includes waiting for a core, the CPU time does not).
"""

import argparse
import glob
import json
import os
import resource
import shutil
import subprocess
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))


def fixtures():
    files = []
    for d in ("prusaslicer", "slic3r", "cura"):
        files += sorted(glob.glob(os.path.join(HERE, d, "*.gcode")))
    files += sorted(glob.glob(os.path.join(HERE, "inkscape", "*.svg")))
    files += sorted(glob.glob(os.path.join(HERE, "inkscape", "src", "*.svg")))
    return files


def head(text, n=3):
    lines = [l.rstrip() for l in text.splitlines() if l.strip()]
    return lines[:n]


def run(binary, path, timeout, scratch):
    csv = os.path.join(scratch, "plan.csv")
    rep = os.path.join(scratch, "plan.json")
    cmd = ["timeout", str(timeout), binary, path, "-o", csv, "--report", rep]
    if path.endswith(".svg"):
        cmd += ["--layers", "10"]
    load = os.getloadavg()[0]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.monotonic()
    p = subprocess.run(cmd, capture_output=True, text=True, errors="replace")
    wall = time.monotonic() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    for f in (csv, rep):
        if os.path.exists(f):
            os.remove(f)
    lines = [l.rstrip().replace(HERE + "/", "") for l in p.stderr.splitlines() if l.strip()]
    warnings = [l for l in lines if l.startswith("warning:")]
    others = [l for l in lines if not l.startswith("warning:")]
    err = others[:12]
    return {"warnings": len(warnings), "warnings_head": warnings[:8], "file": os.path.relpath(path, HERE), "command": " ".join(
                ["pwm-plan-baseline", os.path.relpath(path, HERE), "-o", "X.csv", "--report", "X.json"]
                + (["--layers", "10"] if path.endswith(".svg") else [])),
            "exit": p.returncode, "timed_out": p.returncode == 124, "wall_s": round(wall, 2),
            "cpu_s": round(cpu, 2), "load_avg_1min_at_start": round(load, 2),
            "stderr_head": err, "stdout_tail": [l for l in p.stdout.splitlines() if l.strip()][-3:]}


def error_lines(r):
    """The first lines of stderr that are not warnings (the error, or the panic)."""
    out = []
    for l in r["stderr_head"]:
        l = l.replace(HERE + "/", "")
        if l.startswith("warning:") or l.lstrip().startswith(("at /rustc", "stack backtrace", "0: ", "1: ")):
            continue
        out.append(l.strip())
    return out


def md_row(r):
    code = "timeout (124)" if r["timed_out"] else str(r["exit"])
    if r["timed_out"]:
        msg = "no answer within the timeout"
    elif r["exit"] != 0:
        msg = " / ".join(error_lines(r)[:3])
    else:
        msg = r["stdout_tail"][-1] if r["stdout_tail"] else ""
    msg = msg.replace("|", "\\|")
    if len(msg) > 400:
        msg = msg[:400] + " …"
    return f"| {r['file']} | {code} | {r['wall_s']:.1f} | {r['cpu_s']:.1f} | {r['load_avg_1min_at_start']:.1f} | {msg} |"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bin", default="/usr/local/bin/pwm-plan-baseline")
    ap.add_argument("--timeout", type=int, default=300)
    ap.add_argument("--json", default=os.path.join(HERE, "baseline.json"))
    ap.add_argument("--md", default=None, help="also write the Markdown table here")
    ap.add_argument("files", nargs="*")
    args = ap.parse_args()
    files = [os.path.abspath(f) for f in args.files] or fixtures()
    scratch = tempfile.mkdtemp(prefix="pwm-baseline-")
    results = []
    if os.path.exists(args.json):
        results = json.load(open(args.json))["runs"]
    done = {r["file"] for r in results}
    try:
        for f in files:
            rel = os.path.relpath(f, HERE)
            if rel in done:
                continue
            r = run(args.bin, f, args.timeout, scratch)
            results.append(r)
            print(md_row(r), flush=True)
            version = subprocess.run([args.bin, "--version"], capture_output=True, text=True).stdout.strip()
            with open(args.json, "w") as fh:  # after every run, so an interrupted pass resumes
                json.dump({"binary": args.bin, "version": version, "timeout_s": args.timeout,
                           "runs": results}, fh, indent=1)
                fh.write("\n")
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    if args.md:
        order = {os.path.relpath(f, HERE): k for k, f in enumerate(fixtures())}
        rows = sorted(results, key=lambda r: order.get(r["file"], 1e9))
        with open(args.md, "w") as fh:
            fh.write("| file | exit | wall s | CPU s | load | first lines of the error (or the last line of a success) |\n")
            fh.write("|---|---|---|---|---|---|\n")
            for r in rows:
                fh.write(md_row(r) + "\n")


if __name__ == "__main__":
    main()
