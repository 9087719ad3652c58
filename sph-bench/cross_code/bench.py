#!/usr/bin/env python3
"""Cross-code benchmark driver: the 3D Taylor bar in LAMMPS MACHDYN (smd/tlsph, smd/ulsph) and
in this project (sph-verify scene), each run pinned to one core, interleaved, timed in user CPU.

Run through run.sh (it makes the virtual environment and builds sph-verify). Every run is done
twice, with a short and a long run (twice the steps, or twice the simulated time); the cost of a
step is the difference of the two runs' user CPU time over the difference of their steps, so
set-up (start-up, lattice, first neighbour search, output) cancels. Prints a Markdown table and
writes every run to OUT/runs.csv.
"""

import argparse
import csv
import datetime
import json
import os
import platform
import re
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent.parent

CODES = {
    # name: (kind, variant, label)
    "tlsph": ("lammps", "tlsph", "LAMMPS smd/tlsph (Mie-Grueneisen, Johnson-Cook, hourglass 10)"),
    "ulsph": ("lammps", "ulsph", "LAMMPS smd/ulsph (no correction, no hourglass, linear EOS, linear-plastic)"),
    "tensor": ("project", "tensor", "this project, tensor + fpm"),
    "scalar": ("project", "scalar", "this project, constant scalar + fpm"),
    "hourglass": ("project", "hourglass", "this project, tensor + fpm + hourglass control 0.1"),
}


def fail(msg):
    print(f"bench.py: error: {msg}", file=sys.stderr)
    sys.exit(1)


def lammps_paths():
    """The wheel's lmp binary and the directory of the mpich wheel's libmpi.so.12."""
    try:
        import lammps  # noqa: F401
        from importlib import metadata
    except ImportError as e:
        fail(f"python package lammps not importable ({e}); run run.sh, which installs it")
    lmp = Path(lammps.__file__).resolve().parent / "lmp"
    if not lmp.is_file():
        fail(f"no lmp executable in the lammps wheel at {lmp}")
    try:
        mpi = [p for p in metadata.files("mpich") if "libmpi.so" in str(p)][0].locate().parent
    except Exception as e:  # noqa: BLE001
        fail(f"mpich wheel (libmpi.so.12) not found ({e}); install lammps[mpi]")
    return lmp, Path(mpi).resolve()


def run_timed(cmd, env, log_path):
    """Run cmd, stdout+stderr to log_path; return (user CPU s, wall s). Fails on non-zero exit."""
    t0 = time.perf_counter()
    with open(log_path, "w") as log:
        proc = subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT)
        _, status, ru = os.wait4(proc.pid, 0)
        proc.returncode = os.waitstatus_to_exitcode(status)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        tail = "".join(open(log_path, errors="replace").readlines()[-15:])
        fail(f"{' '.join(map(str, cmd))} exited with {proc.returncode}; log {log_path}:\n{tail}")
    return ru.ru_utime, wall


def run_lammps(args, variant, nsteps, tag, rep):
    log = args.out / f"lammps-{variant}-{tag}-r{rep}.log"
    screen = args.out / f"lammps-{variant}-{tag}-r{rep}.screen"
    env = dict(os.environ, OMP_NUM_THREADS="1")
    env["LD_LIBRARY_PATH"] = ":".join(filter(None, [str(args.mpi_dir), env.get("LD_LIBRARY_PATH", "")]))
    cmd = ["taskset", "-c", str(args.core), str(args.lmp), "-in", str(HERE / "in.taylor_bar"),
           "-var", "style", variant, "-var", "nsteps", str(nsteps), "-log", str(log), "-nocite"]
    user, wall = run_timed(cmd, env, screen)
    text = log.read_text()
    m = re.search(r"XCODE_RESULT style (\S+) atoms (\d+) steps (\d+) time (\S+) neighbours (\S+)", text)
    if not m:
        fail(f"no XCODE_RESULT line in {log}")
    loop = re.search(r"Loop time of (\S+) on 1 procs for (\d+) steps with (\d+) atoms", text)
    if not loop:
        fail(f"no 'Loop time' line (1 proc) in {log}")
    steps = int(loop.group(2))
    if steps != nsteps or int(m.group(3)) != nsteps:
        fail(f"{log}: asked for {nsteps} steps, LAMMPS reports {steps}")
    return {
        "particles": int(loop.group(3)), "steps": steps, "sim_time": float(m.group(4)),
        "neighbours": float(m.group(5)), "user_s": user, "wall_s": wall,
        "loop_s": float(loop.group(1)), "log": str(log),
    }


def project_scene(variant, end, tag):
    base = (HERE / "taylor-bar-3d.toml").read_text()
    name = f"xcode-{variant}-{tag}"
    s, n1 = re.subn(r'(?m)^name = "taylor-bar-3d"$', f'name = "{name}"', base)
    s, n2 = re.subn(r"(?m)^end = \S+$", f"end = {end!r}", s)
    smoothing = "constant-scalar" if variant == "scalar" else "tensor"
    s, n3 = re.subn(r'(?m)^smoothing = "tensor"$', f'smoothing = "{smoothing}"', s)
    if (n1, n2, n3) != (1, 1, 1):
        fail("taylor-bar-3d.toml: expected one name, end and smoothing line to rewrite")
    if variant == "hourglass":
        s += "\n[stabilisation]\nhourglass = 0.1\n"
    return name, s


def run_project(args, variant, end, tag, rep):
    name, text = project_scene(variant, end, tag)
    toml = args.out / f"{name}.toml"
    toml.write_text(text)
    out = args.out / "scenes"
    out.mkdir(exist_ok=True)
    env = dict(os.environ, RAYON_NUM_THREADS="1")
    cmd = ["taskset", "-c", str(args.core), str(args.sph_verify), "scene", str(toml),
           "--out", str(out), "--no-progress"]
    log = args.out / f"{name}-r{rep}.log"
    user, wall = run_timed(cmd, env, log)
    metrics = json.loads((out / name / "metrics.json").read_text())
    if not metrics.get("completed"):
        fail(f"{out / name}/metrics.json: run did not complete ({metrics.get('error')})")
    return {
        "particles": metrics["particles"], "steps": metrics["steps"], "sim_time": metrics["time"],
        "neighbours": float("nan"), "user_s": user, "wall_s": wall,
        "loop_s": metrics["wall_seconds"], "log": str(log),
    }


def measure(args, code, rep, rows):
    kind, variant, _ = CODES[code]
    pair = {}
    for tag, factor in (("short", 1), ("long", 2)):
        if kind == "lammps":
            r = run_lammps(args, variant, args.lammps_steps * factor, tag, rep)
        else:
            r = run_project(args, variant, args.project_end * factor, tag, rep)
        r.update(code=code, rep=rep, length=tag)
        rows.append(r)
        pair[tag] = r
        print(f"  rep {rep} {code:9s} {tag:5s}: {r['steps']:4d} steps, {r['particles']} particles, "
              f"user {r['user_s']:7.2f} s, wall {r['wall_s']:7.2f} s", flush=True)
    s, l = pair["short"], pair["long"]
    if s["particles"] != l["particles"]:
        fail(f"{code}: particle counts differ between short and long run")
    d_steps = l["steps"] - s["steps"]
    d_user = l["user_s"] - s["user_s"]
    d_t = l["sim_time"] - s["sim_time"]
    if d_steps <= 0 or d_t <= 0:
        fail(f"{code}: the long run has no more steps / simulated time than the short one")
    return {
        "us_per_particle_step": d_user / (d_steps * s["particles"]) * 1e6,
        "cpu_s_per_sim_us": d_user / (d_t * 1e6),
        "dt_ns": d_t / d_steps * 1e9,
        "particles": s["particles"],
        "steps": (s["steps"], l["steps"]),
        "window_us": (s["sim_time"] * 1e6, l["sim_time"] * 1e6),
        "whole_long_us": l["user_s"] / (l["steps"] * l["particles"]) * 1e6,
        "neighbours": s["neighbours"],
    }


def machine():
    """The CPU's model name with family, model and stepping ("AMD EPYC" alone is printed for
    Zen 1 and Zen 4 guests alike), and the number of CPUs."""
    info = {}
    try:
        for line in open("/proc/cpuinfo"):
            key, _, value = line.partition(":")
            info.setdefault(key.strip(), value.strip())
    except OSError:
        pass
    model = (f"{info.get('model name', 'unknown')} (family {info.get('cpu family', '?')}"
             f" model {info.get('model', '?')} stepping {info.get('stepping', '?')})")
    return model, os.cpu_count()


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--core", type=int, default=1, help="core every run is pinned to (taskset -c)")
    ap.add_argument("--lammps-steps", type=int, default=250,
                    help="steps of the short LAMMPS run (the long one has twice as many)")
    ap.add_argument("--project-end", type=float, default=2.5e-6,
                    help="simulated end time (s) of the short project run (the long one: twice)")
    ap.add_argument("--codes", default=",".join(CODES), help="comma-separated subset of " + ",".join(CODES))
    ap.add_argument("--out", type=Path, default=HERE / "runs")
    ap.add_argument("--sph-verify", type=Path, default=REPO / "target" / "release" / "sph-verify")
    args = ap.parse_args()

    codes = [c.strip() for c in args.codes.split(",") if c.strip()]
    for c in codes:
        if c not in CODES:
            fail(f"unknown code {c!r}; known: {', '.join(CODES)}")
    if args.repeats < 1:
        fail("--repeats must be >= 1")
    if shutil.which("taskset") is None:
        fail("taskset not found (util-linux)")
    if any(CODES[c][0] == "lammps" for c in codes):
        args.lmp, args.mpi_dir = lammps_paths()
    if any(CODES[c][0] == "project" for c in codes) and not args.sph_verify.is_file():
        fail(f"{args.sph_verify} missing; build it with cargo build --release -p sph-verify")
    if args.out.exists():
        shutil.rmtree(args.out)
    args.out.mkdir(parents=True)

    model, ncpu = machine()
    commit = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", "HEAD"],
                            capture_output=True, text=True).stdout.strip() or "unknown"
    dirty = subprocess.run(["git", "-C", str(REPO), "status", "--porcelain", "--untracked-files=no"],
                           capture_output=True, text=True).stdout.strip()
    try:
        autogroup = open("/proc/self/autogroup").read().strip()
    except OSError:
        autogroup = "n/a"
    started = datetime.datetime.now(datetime.timezone.utc)
    load0 = os.getloadavg()
    print(f"cross-code benchmark: {started:%Y-%m-%d %H:%M} UTC, {model} ({ncpu} CPUs), commit {commit}"
          f"{' (dirty)' if dirty else ''}, core {args.core}, nice {os.nice(0)}, {autogroup}, "
          f"load {load0[0]:.2f}", flush=True)

    rows, results = [], {c: [] for c in codes}
    for rep in range(1, args.repeats + 1):
        for code in codes:
            results[code].append(measure(args, code, rep, rows))

    with open(args.out / "runs.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=["code", "rep", "length", "particles", "steps", "sim_time",
                                          "neighbours", "user_s", "wall_s", "loop_s", "log"])
        w.writeheader()
        w.writerows(rows)

    load1 = os.getloadavg()
    ended = datetime.datetime.now(datetime.timezone.utc)
    version = "n/a"
    for r in rows:
        if r["code"] in ("tlsph", "ulsph"):
            first = Path(r["log"]).read_text().splitlines()[:1]
            version = first[0].strip() if first else version
            break

    def med(code, key):
        return statistics.median(m[key] for m in results[code])

    def mn(code, key):
        return min(m[key] for m in results[code])

    print()
    print(f"Machine: {model}, {ncpu} CPUs ({platform.machine()}); {started:%Y-%m-%d %H:%M}-{ended:%H:%M} UTC;"
          f" commit {commit}{' (dirty)' if dirty else ''}; {version}; every run pinned to core"
          f" {args.core}, single thread; nice {os.nice(0)}, {autogroup}; load average"
          f" {load0[0]:.2f} before, {load1[0]:.2f} after; {args.repeats} interleaved repeats.")
    print("Cost per step = (user CPU of the long run - user CPU of the short run) / (difference in"
          " steps): set-up cancels. LAMMPS short/long = "
          f"{args.lammps_steps}/{2 * args.lammps_steps} steps; project end time "
          f"{args.project_end * 1e6:g}/{2 * args.project_end * 1e6:g} us.")
    print()
    print("| code | particles | steps (short / long) | mean dt | us per particle-step per core (min / median)"
          " | smd/tlsph time / this (min; median) | simulated window (short to long end) | CPU s per simulated us in it (median) | whole long run, incl. set-up (median) |")
    print("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    ref = "tlsph" if "tlsph" in codes else None
    for code in codes:
        steps = results[code][0]["steps"]
        ratio = "n/a"
        if ref:
            ratio = (f"{mn(ref, 'us_per_particle_step') / mn(code, 'us_per_particle_step'):.2f}x; "
                     f"{med(ref, 'us_per_particle_step') / med(code, 'us_per_particle_step'):.2f}x")
        print(f"| {CODES[code][2]} | {results[code][0]['particles']} | {steps[0]} / {steps[1]} |"
              f" {med(code, 'dt_ns'):.2f} ns | {mn(code, 'us_per_particle_step'):.2f} /"
              f" {med(code, 'us_per_particle_step'):.2f} | {ratio} |"
              f" {results[code][0]['window_us'][0]:.2f}-{results[code][0]['window_us'][1]:.2f} us |"
              f" {med(code, 'cpu_s_per_sim_us'):.2f} | {med(code, 'whole_long_us'):.2f} us |")
    print()
    print("mean dt = (simulated time of the long run - that of the short run) / (difference in steps);"
          " CPU s per simulated us over the same window. The last column is the long run's user CPU"
          " over all its particle-steps, set-up included.")
    print()
    print("Per repeat (us per particle-step per core): " + "; ".join(
        f"{c} " + " ".join(f"{m['us_per_particle_step']:.2f}" for m in results[c]) for c in codes))
    nn = [f"{c} {results[c][0]['neighbours']:.2f}" for c in codes if CODES[c][0] == "lammps"]
    if nn:
        print("LAMMPS mean neighbours per particle (excluding itself, end of the short run): " + ", ".join(nn))
    print(f"All runs: {args.out / 'runs.csv'}")


if __name__ == "__main__":
    main()
