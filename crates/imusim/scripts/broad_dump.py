#!/usr/bin/env python3
"""Dump BROAD HDF5 trials to raw little-endian arrays that simucap-imusim's validation reads.

usage: broad_dump.py DATA_DIR OUT_DIR

For every DATA_DIR/*.hdf5 writes OUT_DIR/<trial>/{imu_acc,imu_gyr,opt_pos,opt_quat}.f64
(row-major float64), movement.u8 and meta.txt ("rows N" and "sampling_rate F").
OUT_DIR must be a temporary folder, never inside the repository (the data's licence and the
project's rules: no copies of shared data in the tree). Needs numpy and h5py.

Why Python: h5py is already in the project's venv, while the Rust `hdf5` crate needs libhdf5
from apt and links it at build time; this keeps the crate free of native dependencies.
"""
import os
import sys

import h5py
import numpy as np


def main() -> int:
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    data, out = sys.argv[1], sys.argv[2]
    names = sorted(f for f in os.listdir(data) if f.endswith(".hdf5"))
    for f in names:
        trial = f[: -len(".hdf5")]
        d = os.path.join(out, trial)
        os.makedirs(d, exist_ok=True)
        with h5py.File(os.path.join(data, f), "r") as h:
            rows = h["imu_acc"].shape[0]
            for key, cols in (("imu_acc", 3), ("imu_gyr", 3), ("opt_pos", 3), ("opt_quat", 4)):
                a = np.asarray(h[key][:], dtype="<f8")
                if a.shape != (rows, cols):
                    print(f"{f}: {key} has shape {a.shape}, expected ({rows}, {cols})", file=sys.stderr)
                    return 1
                a.tofile(os.path.join(d, key + ".f64"))
            m = np.asarray(h["movement"][:], dtype=np.uint8)
            if m.shape != (rows,):
                print(f"{f}: movement has shape {m.shape}", file=sys.stderr)
                return 1
            m.tofile(os.path.join(d, "movement.u8"))
            fs = float(h.attrs["sampling_rate"])
        with open(os.path.join(d, "meta.txt"), "w") as mf:
            mf.write(f"rows {rows}\nsampling_rate {fs!r}\n")
        print(trial)
    return 0


if __name__ == "__main__":
    sys.exit(main())
