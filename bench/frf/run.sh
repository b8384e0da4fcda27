#!/usr/bin/env bash
# The whole-process FRF benchmark: `ident frf` on a 10-minute, 10 kHz, 4-channel MCAP recording
# against the same job in scipy on the same samples loaded from .npy, plus the peak memory of
# `ident frf` at 1x and 10x the record length, and its CPU time over wall time (above 1 when it
# uses more than one core). Prints one JSON line.
# Usage: bench/frf/run.sh        (needs python3 with numpy and scipy, and GNU time at /usr/bin/time
#                                 or the bash builtin fallback, which reports no memory)
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
cd "$root"

target="${CARGO_TARGET_DIR:-$root/target}"
cargo build --quiet --release --bin ident --example write_bench_recording
cargo run --quiet --release -p dsp --example write_bench_data -- "$work/npy" >/dev/null
"$target/release/examples/write_bench_recording" "$work/exp1" 1
"$target/release/examples/write_bench_recording" "$work/exp10" 10

measure() { # prints "wall_seconds max_rss_kb cpu_seconds"
  if [ -x /usr/bin/time ]; then
    /usr/bin/time -f "%e %M %U %S" -o "$work/time.txt" "$@" >/dev/null
    read -r e m u s <"$work/time.txt"
    echo "$e $m $(echo "$u + $s" | bc)"
  else
    local t0 t1
    t0=$(date +%s.%N); "$@" >/dev/null; t1=$(date +%s.%N)
    echo "$(echo "$t1 - $t0" | bc) null null"
  fi
}

# The fastest of RUNS runs of each side: this virtual machine's speed drifts between seconds,
# and the fastest run is the one least disturbed by it. Both sides get the same count.
RUNS="${RUNS:-7}"
best() {
  local best_line="" best_t=""
  for _ in $(seq "$RUNS"); do
    line="$(measure "$@")"
    t="${line%% *}"
    if [ -z "$best_t" ] || [ "$(echo "$t < $best_t" | bc)" = 1 ]; then best_t="$t"; best_line="$line"; fi
  done
  echo "$best_line"
}

read -r ident_s ident_rss_1x ident_cpu <<<"$(best "$target/release/ident" frf "$work/exp1" --out "$work/out1" --quiet)"
read -r _ ident_rss_10x _ <<<"$(measure "$target/release/ident" frf "$work/exp10" --out "$work/out10" --quiet)"
read -r scipy_s scipy_rss scipy_cpu <<<"$(best python3 "$here/scipy_frf.py" "$work/npy" "$work/scipy.npz")"
mcap_mb=$(du -m "$work/exp1/runs/noise.mcap" | cut -f1)
python3 - "$ident_s" "$scipy_s" "$ident_rss_1x" "$ident_rss_10x" "$scipy_rss" "$mcap_mb" "$ident_cpu" "$scipy_cpu" <<'PY'
import json, os, sys
i, s, r1, r10, rs, mb, ic, sc = sys.argv[1:]
num = lambda v: None if v == "null" else float(v)
print(json.dumps({
    "bench": "frf-process", "ident_frf_s": float(i), "scipy_s": float(s),
    "speedup_vs_scipy": round(float(s) / float(i), 2),
    "ident_cpu_over_wall": None if ic == "null" else round(float(ic) / float(i), 2),
    "scipy_cpu_over_wall": None if sc == "null" else round(float(sc) / float(s), 2),
    "ident_peak_rss_kb_1x": num(r1), "ident_peak_rss_kb_10x": num(r10), "scipy_peak_rss_kb": num(rs),
    "mcap_mb": int(mb), "cores": os.cpu_count(),
}))
PY
