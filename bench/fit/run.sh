#!/usr/bin/env bash
# Runs the identify fit benchmark and the same fit in scipy, and prints the ratio.
# Usage: bench/fit/run.sh   (needs python3 with numpy and scipy)
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
data="$(mktemp -d)"
trap 'rm -rf "$data"' EXIT

cd "$root"
cargo run --quiet --release -p identify --example write_fit_data -- "$data" >/dev/null
ident_json="$(cargo bench --quiet -p identify --bench fit 2>/dev/null | grep '"bench": "identify-fit"')"
scipy_json="$(python3 "$here/scipy_fit.py" "$data" 5)"
echo "$ident_json"
echo "$scipy_json"
python3 - "$ident_json" "$scipy_json" <<'PY'
import json, sys
a, b = json.loads(sys.argv[1]), json.loads(sys.argv[2])
print(json.dumps({
    "ident_s": a["ident_s"], "scipy_s": b["scipy_s"],
    "speedup_vs_scipy": round(b["scipy_s"] / a["ident_s"], 2),
    "ident_iterations": a["iterations"], "scipy_nfev": b["nfev"],
    "ident_cost": a["cost"], "scipy_cost": b["cost"],
    "max_rel_diff_k": b["max_rel_diff_k_vs_ident"],
    "max_rel_diff_zeta": b["max_rel_diff_zeta_vs_ident"],
    "lines_per_channel": a["lines_per_channel"], "cores": a["cores"],
}))
PY
