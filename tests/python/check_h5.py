#!/usr/bin/env python3
"""Check an HDF5 file written by granseg against a JSON file of expectations, with plain h5py.

Usage: python3 tests/python/check_h5.py FILE.h5 EXPECT.json

EXPECT.json (every key optional):

    {
      "datasets": {
        "/group/name": {
          "dtype": "float64",            # numpy dtype name
          "shape": [2, 3],
          "units": "m",                  # the dataset's `units` attribute
          "description": "...",          # the dataset's `description` attribute
          "values": [[1, 2, 3], [4, 5, 6]],
          "rtol": 0.0, "atol": 0.0       # tolerances for "values" (default: exact)
        }
      },
      "attributes": {
        "/": {"figure": "fig06"},        # object path -> attribute name -> value
        "/group/name": {"n_runs": 10}
      },
      "all_datasets_have_units": true,   # default true: every dataset has a non-empty str `units`
      "exact_datasets": false            # true: the file holds no dataset beyond those listed
    }

A JSON string must come back as a Python `str` (not `bytes`), an integer as a numpy integer, a
number with a fraction or exponent as a numpy float, a list as a 1-D array. NaN and Infinity
are accepted (Python's json reads them) and NaN equals NaN here.

Exit status: 0 all checks pass; 1 some check failed (each failure is printed); 2 bad usage,
unreadable input, or h5py missing.
"""

import json
import math
import sys

try:
    import h5py
    import numpy as np
except ImportError as err:  # pragma: no cover - depends on the machine
    print(f"check_h5: cannot import h5py/numpy ({err}); install it with `pip install h5py`",
          file=sys.stderr)
    sys.exit(2)


def same_number(actual, expected, rtol, atol):
    if isinstance(expected, float) and math.isnan(expected):
        return math.isnan(actual)
    if rtol == 0 and atol == 0:
        return actual == expected
    return abs(actual - expected) <= atol + rtol * abs(expected)


def check_attribute(where, actual, expected, failures):
    if isinstance(expected, str):
        if not isinstance(actual, str):
            failures.append(f"{where}: expected str {expected!r}, found {type(actual).__name__} "
                            f"{actual!r} (strings must be variable-length UTF-8)")
        elif actual != expected:
            failures.append(f"{where}: expected {expected!r}, found {actual!r}")
    elif isinstance(expected, bool):
        failures.append(f"{where}: booleans are not a granseg attribute type")
    elif isinstance(expected, int):
        if not isinstance(actual, np.integer):
            failures.append(f"{where}: expected integer {expected}, found "
                            f"{type(actual).__name__} {actual!r}")
        elif int(actual) != expected:
            failures.append(f"{where}: expected {expected}, found {int(actual)}")
    elif isinstance(expected, float):
        if not isinstance(actual, np.floating):
            failures.append(f"{where}: expected float {expected!r}, found "
                            f"{type(actual).__name__} {actual!r}")
        elif not same_number(float(actual), expected, 0, 0):
            failures.append(f"{where}: expected {expected!r}, found {float(actual)!r}")
    elif isinstance(expected, list):
        arr = np.asarray(actual)
        if arr.ndim != 1 or arr.shape[0] != len(expected):
            failures.append(f"{where}: expected a 1-D array of {len(expected)}, found shape "
                            f"{arr.shape}")
        elif not all(same_number(float(a), float(e), 0, 0) for a, e in zip(arr, expected)):
            failures.append(f"{where}: expected {expected!r}, found {arr.tolist()!r}")
    else:
        failures.append(f"{where}: unsupported expected value {expected!r}")


def check_dataset(f, path, exp, failures):
    if path not in f or not isinstance(f[path], h5py.Dataset):
        failures.append(f"{path}: no such dataset")
        return
    ds = f[path]
    if "dtype" in exp and ds.dtype.name != exp["dtype"]:
        failures.append(f"{path}: expected dtype {exp['dtype']}, found {ds.dtype.name}")
    if "shape" in exp and list(ds.shape) != list(exp["shape"]):
        failures.append(f"{path}: expected shape {exp['shape']}, found {list(ds.shape)}")
    for key in ("units", "description"):
        if key in exp:
            if key not in ds.attrs:
                failures.append(f"{path}: no `{key}` attribute")
            else:
                check_attribute(f"{path}@{key}", ds.attrs[key], exp[key], failures)
    if "values" in exp:
        actual = np.asarray(ds[()])
        expected = np.asarray(exp["values"])
        if expected.size == 0:
            expected = expected.reshape(actual.shape) if actual.size == 0 else expected
        if expected.shape != actual.shape:
            failures.append(f"{path}: values of shape {expected.shape} expected, "
                            f"dataset has shape {actual.shape}")
            return
        rtol, atol = exp.get("rtol", 0.0), exp.get("atol", 0.0)
        if actual.dtype.kind in "iu" and expected.dtype.kind in "iu":
            # Integers compare exactly, as Python ints (uint64 and int64 extremes included).
            pairs = zip(actual.ravel().tolist(), expected.ravel().tolist())
            bad = [(i, a, e) for i, (a, e) in enumerate(pairs) if a != e]
        else:
            pairs = zip(actual.ravel().astype(float).tolist(),
                        expected.ravel().astype(float).tolist())
            bad = [(i, a, e) for i, (a, e) in enumerate(pairs)
                   if not same_number(a, e, rtol, atol)]
        if bad:
            i, a, e = bad[0]
            failures.append(f"{path}: {len(bad)} values differ; first at flat index {i}: "
                            f"expected {e!r}, found {a!r}")


def main(argv):
    if len(argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    h5_path, json_path = argv[1], argv[2]
    try:
        with open(json_path, encoding="utf-8") as fh:
            expect = json.load(fh)
    except (OSError, ValueError) as err:
        print(f"check_h5: cannot read expectations {json_path}: {err}", file=sys.stderr)
        return 2
    failures = []
    try:
        f = h5py.File(h5_path, "r")
    except OSError as err:
        print(f"check_h5: cannot open {h5_path}: {err}", file=sys.stderr)
        return 2
    with f:
        datasets = []
        f.visititems(lambda name, obj: datasets.append("/" + name)
                     if isinstance(obj, h5py.Dataset) else None)
        if expect.get("all_datasets_have_units", True):
            for path in datasets:
                units = f[path].attrs.get("units")
                if not isinstance(units, str) or not units:
                    failures.append(f"{path}: missing or empty str `units` attribute "
                                    f"(found {units!r})")
        expected_datasets = {("/" + p.lstrip("/")): e
                             for p, e in expect.get("datasets", {}).items()}
        if expect.get("exact_datasets", False):
            extra = sorted(set(datasets) - set(expected_datasets))
            if extra:
                failures.append(f"datasets not in the expectations: {extra}")
        for path, exp in expected_datasets.items():
            check_dataset(f, path, exp, failures)
        n_attrs = 0
        for obj_path, attrs in expect.get("attributes", {}).items():
            obj_path = "/" + obj_path.lstrip("/")
            if obj_path not in f:
                failures.append(f"{obj_path}: no such object")
                continue
            obj = f[obj_path]
            for name, value in attrs.items():
                n_attrs += 1
                if name not in obj.attrs:
                    failures.append(f"{obj_path}@{name}: no such attribute")
                else:
                    check_attribute(f"{obj_path}@{name}", obj.attrs[name], value, failures)
    if failures:
        print(f"check_h5: {h5_path}: {len(failures)} check(s) failed:", file=sys.stderr)
        for failure in failures:
            print(f"  - {failure}", file=sys.stderr)
        return 1
    print(f"check_h5: OK ({len(expected_datasets)} datasets, {n_attrs} attributes, "
          f"{len(datasets)} datasets with units)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
