"""Read a granseg run file with h5py: the final state, the segregation state by the paper's
height rule (paper §IV C), and the stage log. Prints one JSON object."""
import json
import sys

import h5py
import numpy as np

with h5py.File(sys.argv[1], "r") as f:
    z = f["final_state/position"][:, 2]          # metres; z = 0 is the plate at rest
    large = f["final_state/species"][:] == 0      # 0 = large, 1 = small
    radius = f["final_state/radius"][:]
    d_large = 2 * radius[large].max()
    top_of_small = z[~large].mean() + 0.3 * d_large
    n_top = int(np.sum(z[large] > top_of_small))
    n_bottom = int(np.sum(z[large] < 0.7 * d_large))
    stages = list(f["stages/name"].asstr()[()])  # the stage log: one 1-D dataset per column
    print(json.dumps({
        "particles": int(z.size),
        "large": int(large.sum()),
        "mean_height_large_dl": float(z[large].mean() / d_large),
        "n_top": n_top,
        "n_bottom": n_bottom,
        "stages": stages,
        "seed": int(f.attrs["seed"]),
    }))
