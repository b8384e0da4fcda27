"""The peer side of the modal-stage benchmark: sdypy-EMA's LSCF on the F-16 FRF.

Makes the FRF of the three accelerations over the force of the level-3 full-grid multisine as
bench/real/peer_lscf.py does (periodic averaging of periods 2-9, the 267 excited lines), writes
it to OUT_CSV (f_hz, then re and im per channel) for the Rust side, and times sdypy-EMA's pole
estimate up to order 100 (`Model.get_poles`: the LSCF poles of every order 1-100; sdypy's
stability check and pole selection are separate steps, not timed) as the median of REPS runs.
Prints one JSON line.

Usage: python3 bench/modal/sdypy_lscf.py DATA_DIR OUT_CSV [REPS]
(needs numpy and sdypy-EMA 0.31: pip install sdypy-EMA==0.31.0)
"""
import json
import os
import sys
import time
import warnings

import numpy as np
import sdypy.EMA as EMA

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "real"))
from peer_lscf import frf  # noqa: E402


def main():
    data, out = sys.argv[1], sys.argv[2]
    reps = int(sys.argv[3]) if len(sys.argv) > 3 else 5
    f, h = frf(os.path.join(data, "f16_fullmsine_L3.csv"))
    cols = [f] + [part for row in h for part in (row.real, row.imag)]
    header = "f_hz," + ",".join(f"re_{i},im_{i}" for i in range(len(h)))
    np.savetxt(out, np.column_stack(cols), delimiter=",", header=header, comments="", fmt="%.17g")
    # sdypy 0.31 names the argument frf_type and warns that it will be frf_form.
    warnings.simplefilter("ignore", DeprecationWarning)
    times = []
    for _ in range(reps):
        model = EMA.Model(
            frf=h, freq=f, lower=f[0], upper=f[-1], pol_order_high=100, frf_type="accelerance"
        )
        t = time.perf_counter()
        model.get_poles(show_progress=False)
        times.append(time.perf_counter() - t)
    print(json.dumps({
        "bench": "sdypy-lscf", "sdypy_s": round(float(np.median(times)), 5),
        "orders": 100, "lines": len(f), "channels": len(h),
    }))


if __name__ == "__main__":
    main()
