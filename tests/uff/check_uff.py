#!/usr/bin/env python3
"""Reads an `frf.uff` written by ident with pyuff and checks it.

Usage:
    check_uff.py FILE [--expected SIDECAR.json] [--channels N] [--lines N]

Checks, always:
  - every dataset is type 58, and they come in pairs per output channel k (0-based):
    an FRF (function type 4, ordinate data type 6 = double complex) followed by its coherence
    (function type 6, ordinate data type 4 = double real);
  - response node k + 2 and reference node 1, both in direction 3 (+Z); function ids 1, 2, 3, ...;
  - the FRF and coherence of a channel share their frequency lines, which increase;
  - every value is finite and the coherence lies in [0, 1].
With --channels / --lines: the number of channels and of lines per channel.
With --expected: a JSON file {"curves": [{"channel", "f_hz", "re", "im", "coherence"}, ...]} in
file order; frequencies must match to 1e-6 (relative; the abscissa has 7 significant digits) and
ordinates to 1e-11 (relative to the largest |H| of the curve; ordinates have 13 digits).

Exits 0 when everything holds, 1 on the first mismatch (printed), 2 on usage errors.
Requires: pyuff, numpy.
"""
import argparse
import json
import sys

import numpy as np
import pyuff


def fail(msg):
    print(f"check_uff: {msg}", file=sys.stderr)
    sys.exit(1)


def close(got, want, tol, what):
    got, want = np.asarray(got), np.asarray(want)
    if got.shape != want.shape:
        fail(f"{what}: {got.shape[0]} values, expected {want.shape[0]}")
    scale = max(np.max(np.abs(want)), 1e-300)
    err = np.max(np.abs(got - want)) / scale if want.size else 0.0
    if not err <= tol:
        fail(f"{what}: relative error {err:.3e} exceeds {tol:.1e}")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("file")
    ap.add_argument("--expected", help="JSON sidecar with the expected curves")
    ap.add_argument("--channels", type=int, help="expected number of output channels")
    ap.add_argument("--lines", type=int, help="expected number of lines per channel")
    args = ap.parse_args()

    sets = pyuff.UFF(args.file).read_sets()
    if isinstance(sets, dict):
        sets = [sets]
    if len(sets) == 0 or len(sets) % 2:
        fail(f"{len(sets)} datasets; expected an FRF and a coherence per channel")
    n_channels = len(sets) // 2
    if args.channels is not None and n_channels != args.channels:
        fail(f"{n_channels} channels, expected {args.channels}")
    expected = None
    if args.expected:
        with open(args.expected) as fh:
            expected = json.load(fh)["curves"]
        if len(expected) != n_channels:
            fail(f"{n_channels} channels in the file, {len(expected)} in {args.expected}")

    for k in range(n_channels):
        frf, coh = sets[2 * k], sets[2 * k + 1]
        for i, (s, ftype, otype) in enumerate([(frf, 4, 6), (coh, 6, 4)]):
            where = f"dataset {2 * k + i + 1} (channel {k})"
            if s["type"] != 58:
                fail(f"{where}: type {s['type']}, expected 58")
            if s["func_type"] != ftype or s["ord_data_type"] != otype:
                fail(f"{where}: function type {s['func_type']} / ordinate type {s['ord_data_type']}, "
                     f"expected {ftype} / {otype}")
            if s["func_id"] != 2 * k + i + 1:
                fail(f"{where}: function id {s['func_id']}, expected {2 * k + i + 1}")
            if (s["rsp_node"], s["rsp_dir"], s["ref_node"], s["ref_dir"]) != (k + 2, 3, 1, 3):
                fail(f"{where}: nodes {s['rsp_node']}:{s['rsp_dir']} / {s['ref_node']}:{s['ref_dir']}, "
                     f"expected {k + 2}:3 / 1:3")
            if s["num_pts"] != len(s["x"]) or len(s["x"]) != len(s["data"]):
                fail(f"{where}: {s['num_pts']} points declared, {len(s['x'])} abscissae, "
                     f"{len(s['data'])} values")
            if args.lines is not None and len(s["x"]) != args.lines:
                fail(f"{where}: {len(s['x'])} lines, expected {args.lines}")
            if not (np.all(np.isfinite(s["x"])) and np.all(np.isfinite(s["data"]))):
                fail(f"{where}: non-finite values")
            if np.any(np.diff(s["x"]) <= 0):
                fail(f"{where}: frequencies do not increase")
        if not np.iscomplexobj(frf["data"]):
            fail(f"channel {k}: the FRF is not complex")
        close(coh["x"], frf["x"], 1e-12, f"channel {k}: coherence lines vs FRF lines")
        c = np.real(coh["data"])
        if np.any(c < 0) or np.any(c > 1):
            fail(f"channel {k}: coherence outside [0, 1]")
        if expected is not None:
            e = expected[k]
            name = e["channel"]
            if frf["rsp_ent_name"].strip() != name[:10]:
                fail(f"channel {k}: response entity {frf['rsp_ent_name']!r}, expected {name[:10]!r}")
            close(frf["x"], e["f_hz"], 1e-6, f"{name}: f_hz")
            h = np.asarray(e["re"]) + 1j * np.asarray(e["im"])
            close(frf["data"], h, 1e-11, f"{name}: H")
            close(c, e["coherence"], 1e-11, f"{name}: coherence")
    print(f"check_uff: {args.file}: {n_channels} channels, {len(sets)} datasets OK")


if __name__ == "__main__":
    main()
