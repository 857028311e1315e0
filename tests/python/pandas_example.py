"""Load the tables of a granseg run file into pandas, one line each: the stage log (/stages) and
the time series (/series) are parallel 1-D datasets of one length. Prints one JSON object; exits
with status 3 and a reason on stderr when pandas is not installed."""
import json
import sys

import h5py

try:
    import pandas as pd
except ImportError:
    print("pandas is not installed (pip install pandas)", file=sys.stderr)
    sys.exit(3)

with h5py.File(sys.argv[1], "r") as f:
    stages = pd.DataFrame({k: f["stages"][k][()] for k in f["stages"]})
    series = pd.DataFrame({k: f["series"][k][()] for k in f["series"]})
    # Strings come back as bytes, enumerations as their integers with the names in the dtype.
    names = [n.decode() for n in stages["name"]]
    kinds = h5py.check_enum_dtype(f["stages/kind"].dtype)
    species = h5py.check_enum_dtype(f["final_state/species"].dtype)
    print(json.dumps({
        "stage_rows": len(stages),
        "stage_columns": sorted(stages.columns),
        "names": names,
        "kinds": [int(k) for k in stages["kind"]],
        "kind_names": {k: int(v) for k, v in kinds.items()},
        "came_to_rest": [int(c) for c in stages["came_to_rest"]],
        "end_s": [float(t) for t in stages["end_s"]],
        "series_rows": len(series),
        "series_columns": sorted(series.columns),
        "last_pair_events": int(series["events_pair"].iloc[-1]),
        "species_names": {k: int(v) for k, v in species.items()},
    }))
