#!/usr/bin/env bash
# The modal stage (ident's LSCF with stabilisation, clustering, refinement and the synthesis'
# residue fit) against sdypy-EMA's LSCF up to order 100, on the same F-16 FRF (3 channels x 267
# lines). Usage: bench/modal/run.sh DATA_DIR   (DATA_DIR holds f16_fullmsine_L3.csv, see
# bench/real/README.md; needs python3 with numpy and sdypy-EMA 0.31)
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
data="$(cd "$1" && pwd)"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT

cd "$root"
sdypy_json="$(python3 "$here/sdypy_lscf.py" "$data" "$tmp/frf.csv" 5)"
ident_json="$(cargo bench --quiet -p identify --bench modal -- "$tmp/frf.csv" 2>/dev/null | grep '"bench": "identify-modal"')"
echo "$ident_json"
echo "$sdypy_json"
python3 - "$ident_json" "$sdypy_json" <<'PY'
import json, sys
a, b = json.loads(sys.argv[1]), json.loads(sys.argv[2])
print(json.dumps({
    "ident_orders_100_s": a["ident_orders_100_s"], "ident_default_s": a["ident_default_s"],
    "sdypy_s": b["sdypy_s"],
    "speedup_vs_sdypy": round(b["sdypy_s"] / a["ident_orders_100_s"], 2),
    "lines": a["lines"], "channels": a["channels"], "cores": a["cores"],
}))
PY
