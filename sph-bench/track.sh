#!/usr/bin/env bash
# Performance tracking: run criterion benchmarks of sph-bench, append their results to the
# machine-tagged history reports/bench_history.csv and compare each with the last entry of the
# same benchmark from the same CPU model.
#
#   sph-bench/track.sh [--bench core|step]... [--history FILE] [--noise PERCENT] [--no-run]
#                      [--dry-run] [--table] [FILTER] [-- CRITERION_ARGS...]
#
#   sph-bench/track.sh 3d_n10648                  # the core benchmarks of the 10^4 3D set
#   sph-bench/track.sh --bench step 3d_n97336     # the 3D whole-step benchmarks
#   sph-bench/track.sh --table                    # print the latest entries as Markdown, no run
#
# Runs `cargo bench -p sph-bench [--bench B]... -- --save-baseline track [FILTER]
# [CRITERION_ARGS]` (criterion keeps its own comparison against the previous `track` baseline
# on this machine in target/criterion, and prints it), then reads every
# target/criterion/**/track/estimates.json written by this run. One row per benchmark:
#
#   date (UTC, ISO 8601), commit (short hash, "-dirty" with uncommitted changes to tracked
#   files), cpu_model (/proc/cpuinfo "model name" with family, model and stepping), benchmark (criterion's full id),
#   estimate_ns, lower_ns, upper_ns (criterion's typical estimate, the slope where it has one,
#   else the mean, with its 95 % confidence interval, per iteration)
#
# A benchmark is flagged REGRESSION when its new interval lies wholly above the previous
# entry's widened by the run-to-run noise (lower_ns > previous upper_ns x (1 + PERCENT/100)),
# "faster" when wholly below (upper_ns < previous lower_ns x (1 - PERCENT/100)); otherwise
# "same". PERCENT (--noise, default 10) is there because criterion's interval is a within-run
# statistic: two runs of one commit on the shared 2-core machine differed by 5-45 %, well outside
# it (reports/BENCHMARKS.md, "Performance history"); --noise 0 compares the intervals alone.
# Exit code 3 if any regression was flagged (the rows are appended anyway).
#
# --no-run reads the estimates of the last run instead of running (FILTER then keeps the
# benchmark ids that contain it); --dry-run compares and prints without appending; --table
# prints the latest entry of each benchmark on this CPU as a Markdown table. Needs cargo and
# python3 (standard library only). Not run by CI (.ci/run keeps the `cargo bench -- --test`
# smoke run).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
repo="$(cd "$here/.." && pwd)"
history="$repo/reports/bench_history.csv"
benches=()
filter=()
extra=()
run=1
dry=0
table=0
baseline=track
noise=10

die() { echo "track.sh: error: $*" >&2; exit 1; }

while [ $# -gt 0 ]; do
  case "$1" in
    --bench) [ $# -ge 2 ] || die "--bench needs a name"; benches+=(--bench "$2"); shift 2 ;;
    --history) [ $# -ge 2 ] || die "--history needs a file"; history="$2"; shift 2 ;;
    --noise) [ $# -ge 2 ] || die "--noise needs a percentage"; noise="$2"; shift 2 ;;
    --no-run) run=0; shift ;;
    --dry-run) dry=1; shift ;;
    --table) table=1; run=0; shift ;;
    -h|--help) awk 'NR > 1 && /^#/ { sub(/^# ?/, ""); print; next } NR > 1 { exit }' "$0"; exit 0 ;;
    --) shift; extra=("$@"); break ;;
    -*) die "unknown option $1 (criterion options go after --)" ;;
    *) filter+=("$1"); shift ;;
  esac
done

command -v python3 >/dev/null || die "python3 not found"
target="${CARGO_TARGET_DIR:-$repo/target}"
crit="$target/criterion"

commit="$(git -C "$repo" rev-parse --short HEAD)" || die "not a git checkout: $repo"
if [ -n "$(git -C "$repo" status --porcelain --untracked-files=no)" ]; then commit="$commit-dirty"; fi
# The model name alone can hide different CPUs ("AMD EPYC" is printed for Zen 1 and Zen 4
# guests alike), so the family, model and stepping numbers are part of the tag.
field() { grep -m1 "^$1[[:space:]]*:" /proc/cpuinfo 2>/dev/null | cut -d: -f2- | sed 's/^ *//'; }
cpu="$(field 'model name')"
[ -n "$cpu" ] || cpu="$(uname -m)"
cpu="$cpu (family $(field 'cpu family') model $(field model) stepping $(field stepping))"

stamp="$(mktemp)"
trap 'rm -f "$stamp"' EXIT
if [ "$run" = 1 ]; then
  echo "== cargo bench -p sph-bench ${benches[*]} -- --save-baseline $baseline ${filter[*]} ${extra[*]}"
  (cd "$repo" && cargo bench -p sph-bench "${benches[@]}" -- --save-baseline "$baseline" \
    "${filter[@]}" "${extra[@]}") || die "cargo bench failed"
  newer="$stamp"
else
  newer=""
fi

python3 - "$history" "$crit" "$baseline" "$newer" "$commit" "$cpu" "$dry" "$table" "$noise" \
  "${filter[@]}" <<'PY'
import csv, datetime, json, os, sys
from pathlib import Path

history, crit, baseline, newer, commit, cpu, dry, table, noise = sys.argv[1:10]
filters = sys.argv[10:]
try:
    noise = float(noise) / 100.0
    assert 0.0 <= noise < 1.0
except (ValueError, AssertionError):
    sys.exit(f"track.sh: error: --noise must be a percentage in [0, 100), got {sys.argv[9]!r}")
dry, table = dry == "1", table == "1"
FIELDS = ["date", "commit", "cpu_model", "benchmark", "estimate_ns", "lower_ns", "upper_ns"]

rows = []
if os.path.exists(history):
    with open(history, newline="") as f:
        r = csv.DictReader(f)
        if r.fieldnames != FIELDS:
            sys.exit(f"track.sh: error: {history}: header {r.fieldnames}, expected {FIELDS}")
        rows = list(r)

def fmt(ns):
    ns = float(ns)
    for unit, s in (("s", 1e9), ("ms", 1e6), ("us", 1e3)):
        if ns >= s:
            return f"{ns / s:.3f} {unit}"
    return f"{ns:.2f} ns"

if table:
    latest = {}
    for row in rows:
        if row["cpu_model"] == cpu and all(f in row["benchmark"] for f in filters):
            latest[row["benchmark"]] = row
    print(f"Latest entries of {history} on {cpu!r}:\n")
    print("| benchmark | estimate | 95 % interval | date | commit |")
    print("| --- | ---: | ---: | --- | --- |")
    for name in sorted(latest):
        r = latest[name]
        print(f"| `{name}` | {fmt(r['estimate_ns'])} | {fmt(r['lower_ns'])} - {fmt(r['upper_ns'])} |"
              f" {r['date'][:16]} | `{r['commit']}` |")
    sys.exit(0)

cut = os.path.getmtime(newer) if newer else None
found = []
root = Path(crit)
if root.is_dir():
    for est in root.rglob(f"{baseline}/estimates.json"):
        if cut is not None and est.stat().st_mtime < cut:
            continue  # not written by this run
        bench = json.loads((est.parent / "benchmark.json").read_text())
        if cut is None and not all(f in bench["full_id"] for f in filters):
            continue
        e = json.loads(est.read_text())
        stat = e.get("slope") or e["mean"]
        ci = stat["confidence_interval"]
        found.append((bench["full_id"], stat["point_estimate"], ci["lower_bound"], ci["upper_bound"]))
if not found:
    sys.exit(f"track.sh: error: no {baseline}/estimates.json under {crit}"
             + (" written by this run (did the filter match any benchmark?)" if cut else ""))

now = datetime.datetime.now(datetime.timezone.utc).replace(microsecond=0).isoformat()
last = {}
for row in rows:
    if row["cpu_model"] == cpu:
        last[row["benchmark"]] = row
regressions = 0
print(f"\n{'benchmark':58s} {'estimate':>12s} {'interval':>27s}  against the last entry on this CPU")
new_rows = []
for name, est, lo, hi in sorted(found):
    prev = last.get(name)
    if prev is None:
        verdict = "first entry"
    else:
        plo, phi, pest = float(prev["lower_ns"]), float(prev["upper_ns"]), float(prev["estimate_ns"])
        change = f"{(est / pest - 1) * 100:+.1f} % vs {fmt(pest)} ({prev['commit']}, {prev['date'][:10]})"
        if lo > phi * (1.0 + noise):
            verdict, regressions = f"REGRESSION {change}", regressions + 1
        elif hi < plo * (1.0 - noise):
            verdict = f"faster {change}"
        else:
            verdict = f"same (within the intervals +-{noise * 100:g} %) {change}"
    print(f"{name:58s} {fmt(est):>12s} {fmt(lo):>12s} - {fmt(hi):>12s}  {verdict}")
    new_rows.append(dict(zip(FIELDS, [now, commit, cpu, name, f"{est:.1f}", f"{lo:.1f}", f"{hi:.1f}"])))

if dry:
    print(f"\n--dry-run: {len(new_rows)} rows not appended to {history}")
else:
    fresh = not os.path.exists(history)
    with open(history, "a", newline="") as f:
        w = csv.DictWriter(f, fieldnames=FIELDS, lineterminator="\n")
        if fresh:
            w.writeheader()
        w.writerows(new_rows)
    print(f"\nappended {len(new_rows)} rows to {history}")
if regressions:
    print(f"{regressions} regression(s) beyond the measured interval and {noise * 100:g} % noise",
          file=sys.stderr)
    sys.exit(3)
PY
