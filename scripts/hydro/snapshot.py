#!/usr/bin/python3
"""Shared helpers of the SPH analysis scripts (sod.py, sedov.py, evrard.py, gresho.py):
read a stardag run's snapshots and statistics.csv, and the common command line.

    from snapshot import read_snapshot, read_statistics
    snap = read_snapshot("output/sod")          # the last snapshot; snapshot=N for another
    snap.time, snap.box, snap.gamma, snap.gas["Density"], snap.param("ics.n")
    stats = read_statistics("output/sod")       # dict of numpy columns of statistics.csv

Gas arrays are sorted by ParticleIDs, so that two snapshots of one run line up.
"""
import argparse
import csv
import importlib.util
import json
import math
import sys
from pathlib import Path

import h5py
import numpy as np

GAS_FIELDS = ("Coordinates", "Velocities", "Masses", "Density", "InternalEnergy",
              "SmoothingLength", "ParticleIDs")


EXACT_DIR = Path(__file__).resolve().parents[1] / "exact"


def exact_module(name):
    """scripts/exact/NAME.py as a module named exact_NAME (sedov.py and gresho.py here have
    the same names as their exact solutions, so a plain import would find this folder's)."""
    key = "exact_" + name
    if key not in sys.modules:
        spec = importlib.util.spec_from_file_location(key, EXACT_DIR / f"{name}.py")
        module = importlib.util.module_from_spec(spec)
        sys.modules[key] = module
        spec.loader.exec_module(module)
    return sys.modules[key]


def snapshot_path(output_dir, snapshot=None):
    """snapshot_NNNN.hdf5 of the directory: number `snapshot`, or the last one."""
    output_dir = Path(output_dir)
    if snapshot is not None:
        path = output_dir / f"snapshot_{int(snapshot):04d}.hdf5"
        if not path.exists():
            raise FileNotFoundError(f"{path} does not exist")
        return path
    paths = sorted(output_dir.glob("snapshot_[0-9][0-9][0-9][0-9].hdf5"))
    if not paths:
        raise FileNotFoundError(f"no snapshot_NNNN.hdf5 in {output_dir}")
    return paths[-1]


def _parse_value(text):
    """A /Parameters attribute (the YAML text of the resolved value) as a Python value."""
    if isinstance(text, bytes):
        text = text.decode()
    if not isinstance(text, str):
        return text
    s = text.strip()
    if s in ("null", "~", ""):
        return None
    if s in ("true", "false"):
        return s == "true"
    try:
        return int(s)
    except ValueError:
        pass
    try:
        return float(s)
    except ValueError:
        pass
    if s.startswith("[") and s.endswith("]"):
        return [_parse_value(p) for p in s[1:-1].split(",") if p.strip()]
    return s


class Snapshot:
    """One snapshot: time, box (3 sides), the resolved parameters and the gas arrays."""

    def __init__(self, path):
        self.path = Path(path)
        with h5py.File(self.path, "r") as f:
            header = f["Header"].attrs
            self.time = float(header["Time"])
            box = np.atleast_1d(np.asarray(header["BoxSize"], dtype=float))
            self.box = np.repeat(box, 3) if box.size == 1 else box
            self.parameters = {}
            if "Parameters" in f:
                # String attributes, and datasets for values too long for an attribute.
                group = f["Parameters"]
                self.parameters = {k: _parse_value(v) for k, v in group.attrs.items()}
                self.parameters.update({k: _parse_value(v[()]) for k, v in group.items()
                                        if isinstance(v, h5py.Dataset)})
            gas = f["PartType0"]
            self.gas = {name: gas[name][...] for name in GAS_FIELDS if name in gas}
        order = np.argsort(self.gas["ParticleIDs"], kind="stable")
        self.gas = {name: a[order] for name, a in self.gas.items()}

    def param(self, key, default=None):
        value = self.parameters.get(key)
        return default if value is None else value

    @property
    def gamma(self):
        return float(self.param("hydro.gamma", 5.0 / 3.0))

    @property
    def periodic(self):
        return bool(self.param("ics.periodic", True))

    @property
    def pressure(self):
        return (self.gamma - 1.0) * self.gas["Density"] * self.gas["InternalEnergy"]

    @property
    def entropy(self):
        """The entropic function A = P / rho^gamma."""
        return self.pressure / self.gas["Density"] ** self.gamma

    def offsets(self, centre):
        """Coordinates minus centre, wrapped to the nearest periodic image when periodic."""
        d = self.gas["Coordinates"] - np.asarray(centre, dtype=float)
        if self.periodic:
            d -= self.box * np.round(d / self.box)
        return d


def read_snapshot(output_dir, snapshot=None):
    return Snapshot(snapshot_path(output_dir, snapshot))


def read_statistics(output_dir):
    """statistics.csv as a dict of numpy arrays, one per column."""
    with open(Path(output_dir) / "statistics.csv") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise ValueError(f"{output_dir}/statistics.csv has no rows")
    return {key: np.array([float(r[key]) for r in rows]) for key in rows[0]}


def bin_means(x, values, edges):
    """Mean of `values` in each bin of x (NaN where a bin holds no particle), and the counts."""
    index = np.digitize(x, edges) - 1
    inside = (index >= 0) & (index < len(edges) - 1)
    counts = np.bincount(index[inside], minlength=len(edges) - 1).astype(float)
    sums = np.bincount(index[inside], weights=values[inside], minlength=len(edges) - 1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(counts > 0, sums / np.maximum(counts, 1), np.nan), counts


def clean(value):
    """JSON-safe: numpy scalars to Python, non-finite floats to None."""
    if isinstance(value, dict):
        return {k: clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [clean(v) for v in value]
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (np.floating, float)):
        value = float(value)
        return value if math.isfinite(value) else None
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def main(description, analyse, plot, argv=None, snapshot_option=True):
    """The command line every script shares: OUTPUT_DIR [--snapshot N] [--png FILE]; prints
    analyse(output_dir, snapshot) as one JSON object and calls plot(...) when --png is given."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("output_dir", help="the run's output.directory")
    if snapshot_option:
        parser.add_argument("--snapshot", type=int, default=None,
                            help="snapshot number (default: the last one)")
    parser.add_argument("--png", help="also write a plot here")
    args = parser.parse_args(argv)
    snapshot = getattr(args, "snapshot", None)
    try:
        figures = analyse(args.output_dir, snapshot)
    except (OSError, ValueError, KeyError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    print(json.dumps(clean(figures), indent=1))
    if args.png:
        import matplotlib
        matplotlib.use("Agg")
        plot(args.output_dir, snapshot, args.png)
    return 0
