#!/usr/bin/env bash
# Runs the dsp spectral benchmark and the same job in scipy, and prints the ratio.
# Usage: bench/spectral/run.sh   (needs python3 with numpy and scipy)
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
data="$(mktemp -d)"
trap 'rm -rf "$data"' EXIT

cd "$root"
cargo run --quiet --release -p dsp --example write_bench_data -- "$data" >/dev/null
ident_json="$(cargo bench --quiet -p dsp --bench spectral 2>/dev/null | grep '"bench": "dsp-spectral"')"
scipy_json="$(python3 "$here/scipy_spectral.py" "$data" 3)"
echo "$ident_json"
echo "$scipy_json"
python3 - "$ident_json" "$scipy_json" <<'PY'
import json, sys
a, b = json.loads(sys.argv[1]), json.loads(sys.argv[2])
print(json.dumps({
    "ident_s": a["ident_s"], "scipy_s": b["scipy_s"], "floor_s": a["floor_s"],
    "speedup_vs_scipy": round(b["scipy_s"] / a["ident_s"], 2),
    "ratio_to_floor": a["floor_ratio"], "cores": a["cores"],
    "stream_peak_rss_kb_1x": a["stream_peak_rss_kb_1x"],
    "stream_peak_rss_kb_10x": a["stream_peak_rss_kb_10x"],
}))
PY
