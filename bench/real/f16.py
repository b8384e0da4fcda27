"""The F-16 full-grid multisine records as both reference scripts read them (numpy only).

A record is the benchmark's CSV file with a time column added (bench/real/README.md): 9 periods
of 8192 samples at 400 Hz, the first a transient; the excited lines are 41..307
(2.002-14.990 Hz).
"""
import json
import os
import sys

import numpy as np

FS = 400.0
PERIOD = 8192
LINES = np.arange(41, 308)
OUTPUTS = ["acc_exc", "acc_wing", "acc_payload"]


def read_columns(path):
    """The record's columns by name."""
    with open(path) as f:
        header = f.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    return {name: data[:, i] for i, name in enumerate(header)}


def period_spectra(x):
    """The spectrum of every period of x but the first (periods x all rfft lines)."""
    n_periods = len(x) // PERIOD
    periods = x[PERIOD : n_periods * PERIOD].reshape(n_periods - 1, PERIOD)
    return np.fft.rfft(periods, axis=1)


DATA_SETS = ["f16_fullmsine_L3", "f16_fullmsine_L5"]


def print_reference(out, modes, data_dir):
    """Adds modes(path) of every data set of data_dir to out and prints it as JSON."""
    for name in DATA_SETS:
        out[name] = modes(os.path.join(data_dir, name + ".csv"))
    json.dump(out, sys.stdout, indent=2)
    print()
