#!/usr/bin/env python3
"""Whole-step cost and peak memory per particle against particle count (issue 17's "Scale").

The scene is the cross-code Taylor bar (../cross_code/taylor-bar-3d.toml: tensor + fpm,
Mie-Grueneisen, Johnson-Cook, rigid wall, support 2.01 dx, about 30 neighbours) with dx
scaled so that the bar holds about N particles, for each N of --sizes. Each size runs twice,
a short and a long run (about --steps and 2 --steps steps), pinned to one core with one rayon
thread; the cost of a step is the difference of the two runs' user CPU time over the
difference of their steps, so the set-up (fill, first neighbour build) cancels. The peak
resident set is the long run's (getrusage of that child alone, via os.wait4), divided by N.
Not part of CI.

    python3 sph-bench/scaling/scaling.py --sph-verify target/release/sph-verify \\
        [--sizes 1e4,1e5,1e6] [--steps 10] [--repeats 2] [--core 1] [--out DIR]

Prints a Markdown table and writes DIR/scaling_runs.csv (one row per run).
"""

import argparse
import csv
import datetime
import json
import os
import pathlib
import re
import subprocess
import sys
import tempfile

HERE = pathlib.Path(__file__).resolve().parent
BASE = HERE.parent / "cross_code" / "taylor-bar-3d.toml"
DX0, N0 = 0.38e-3, 21172  # the base scene's dx and particle count


def fail(msg):
    print(f"scaling.py: error: {msg}", file=sys.stderr)
    sys.exit(1)


def scene_text(n_target, steps, tag):
    """The base scene with dx for about n_target particles and an end time of about `steps`
    CFL steps (dt = cfl h / (c0 + v) at the start; the run's own count is what is used)."""
    text = BASE.read_text()
    dx = DX0 * (N0 / n_target) ** (1.0 / 3.0)
    end = steps * 0.3 * 1.005 * dx / (4570.0 + 200.0)
    for key, value in (("dx", f"{dx:.6e}"), ("end", f"{end:.6e}"), ("name", f'"{tag}"')):
        text, k = re.subn(rf"(?m)^{key} = .*$", f"{key} = {value}", text, count=1)
        if k != 1:
            fail(f"{BASE}: no line `{key} = ...` to replace")
    return text


def run(args, n_target, steps, tag, workdir):
    toml = workdir / f"{tag}.toml"
    toml.write_text(scene_text(n_target, steps, tag))
    out = workdir / f"out-{tag}"
    cmd = ["taskset", "-c", str(args.core), str(args.sph_verify), "scene", str(toml),
           "--out", str(out)]
    env = dict(os.environ, RAYON_NUM_THREADS="1")
    log = open(workdir / f"{tag}.log", "w")
    t0 = datetime.datetime.now()
    p = subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT)
    _, status, ru = os.wait4(p.pid, 0)
    wall = (datetime.datetime.now() - t0).total_seconds()
    log.close()
    if os.waitstatus_to_exitcode(status) != 0:
        fail(f"{' '.join(cmd)} failed; see {workdir / (tag + '.log')}")
    metrics = next(out.rglob("metrics.json"), None)
    if metrics is None:
        fail(f"no metrics.json under {out}")
    m = json.loads(metrics.read_text())
    return {"particles": m["particles"], "steps": m["steps"], "user_s": ru.ru_utime,
            "wall_s": wall, "maxrss_kib": ru.ru_maxrss}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sph-verify", required=True, type=pathlib.Path)
    ap.add_argument("--sizes", default="1e4,1e5,1e6")
    ap.add_argument("--steps", type=int, default=10, help="steps of the short run (long: twice)")
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--core", type=int, default=1)
    ap.add_argument("--out", type=pathlib.Path, default=None)
    args = ap.parse_args()
    if not args.sph_verify.is_file():
        fail(f"{args.sph_verify} not found (cargo build --release -p sph-verify)")
    sizes = [int(float(s)) for s in args.sizes.split(",")]
    workdir = pathlib.Path(tempfile.mkdtemp(prefix="sph-scaling-"))
    out_dir = args.out or workdir
    out_dir.mkdir(parents=True, exist_ok=True)
    rows = []
    # Repeats outermost, sizes inside: the sizes are interleaved in time.
    for rep in range(args.repeats):
        for n in sizes:
            for length, steps in (("short", args.steps), ("long", 2 * args.steps)):
                tag = f"n{n}-{length}-r{rep}"
                r = run(args, n, steps, tag, workdir)
                r.update({"n_target": n, "length": length, "rep": rep})
                rows.append(r)
                print(f"  {tag}: {r['particles']} particles, {r['steps']} steps, "
                      f"user {r['user_s']:.2f} s, max RSS {r['maxrss_kib'] / 1024:.0f} MiB",
                      flush=True)
    with open(out_dir / "scaling_runs.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=["n_target", "rep", "length", "particles", "steps",
                                          "user_s", "wall_s", "maxrss_kib"])
        w.writeheader()
        for r in rows:
            w.writerow({k: r[k] for k in w.fieldnames})
    print()
    print("| particles | us per particle-step (min / median over repeats) | peak RSS, long run (MiB) | bytes per particle | marginal bytes per particle (from the size before) |")
    print("| ---: | ---: | ---: | ---: | ---: |")
    prev = None
    for n in sizes:
        costs, rss, parts = [], [], None
        for rep in range(args.repeats):
            s = next(r for r in rows if r["n_target"] == n and r["rep"] == rep and r["length"] == "short")
            l = next(r for r in rows if r["n_target"] == n and r["rep"] == rep and r["length"] == "long")
            if l["steps"] <= s["steps"]:
                fail(f"n {n}: the long run has no more steps than the short one")
            costs.append((l["user_s"] - s["user_s"]) / (l["steps"] - s["steps"]) / l["particles"] * 1e6)
            rss.append(l["maxrss_kib"])
            parts = l["particles"]
        costs.sort()
        med = costs[len(costs) // 2] if len(costs) % 2 else 0.5 * (costs[len(costs) // 2 - 1] + costs[len(costs) // 2])
        marginal = "" if prev is None else f"{(max(rss) - prev[1]) * 1024 / (parts - prev[0]):.0f}"
        prev = (parts, max(rss))
        print(f"| {parts} | {costs[0]:.3f} / {med:.3f} | {max(rss) / 1024:.0f} | {max(rss) * 1024 / parts:.0f} | {marginal} |")
    print(f"\nruns: {out_dir / 'scaling_runs.csv'}; scenes and logs: {workdir}")


if __name__ == "__main__":
    main()
