"""Check figure files with plain h5py: `python3 check_figures.py DIR ID [ID ...]`.

For every ID: DIR/ID.h5 opens; it has the root attributes `figure` (= ID), `paper`, `quality`;
it holds at least one dataset; every dataset has a non-empty `units` string and a `description`;
every float value is finite, except in datasets with a `missing` attribute (which says what NaN
means there). Prints one line per problem and exits 1 if there is any."""
import sys

import h5py
import numpy as np

problems = []
directory, ids = sys.argv[1], sys.argv[2:]
for fid in ids:
    path = f"{directory}/{fid}.h5"
    try:
        f = h5py.File(path, "r")
    except OSError as e:
        problems.append(f"{path}: cannot open: {e}")
        continue
    with f:
        for attr in ("figure", "paper", "quality"):
            if attr not in f.attrs:
                problems.append(f"{path}: root attribute {attr!r} missing")
        if f.attrs.get("figure") != fid:
            problems.append(f"{path}: @figure = {f.attrs.get('figure')!r}")
        count = 0

        def check(name, obj):
            global count
            if not isinstance(obj, h5py.Dataset):
                return
            count += 1
            units = obj.attrs.get("units")
            if not isinstance(units, str) or not units:
                problems.append(f"{path}:/{name}: no units")
            if not isinstance(obj.attrs.get("description"), str):
                problems.append(f"{path}:/{name}: no description")
            values = obj[()]
            if np.issubdtype(values.dtype, np.floating):
                bad = ~np.isfinite(values)
                if bad.any() and "missing" not in obj.attrs:
                    problems.append(f"{path}:/{name}: {int(bad.sum())} non-finite values and no `missing` attribute")
                if np.isinf(values).any():
                    problems.append(f"{path}:/{name}: infinite values")

        f.visititems(check)
        if count == 0:
            problems.append(f"{path}: no datasets")

for p in problems:
    print(p)
sys.exit(1 if problems else 0)
