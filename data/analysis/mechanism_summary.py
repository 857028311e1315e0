"""Summarise the Fig. 7 mechanism runs (data/samples/mechanism_*.toml): p by the height rule at
rest, at the end of the reduce stage, and during shaking at four fixed phases, and the vertical
transport of the large particles by distance to the side walls, as mean ± standard error over
the seeds of each config.

    python3 data/analysis/mechanism_summary.py RUN_DIR

RUN_DIR holds run files named CONFIG_sSEED.h5 (CONFIG: the sample file's name without .toml),
as the loop in docs/physics-findings.md writes them. Needs h5py and numpy.
"""

import collections
import math
import pathlib
import re
import sys

import h5py
import numpy as np

# p during shaking: the mean over the last half of the shake's cycles (sampled once per cycle)
SHAKE_FROM = 0.5
PHASES = (0, 90, 180, 270)
# zones of the flow field's distance to the nearest side (cells of 1 d_L): zone 0 is the layer
# at the walls, zones 1-2 the ring inside it, zones >= 3 the centre (the tube is 10.5 d_L wide)
GROUPS = {"wall": slice(0, 1), "ring": slice(1, 3), "centre": slice(3, None), "all": slice(None)}


def mean_se(values):
    v = [x for x in values if not math.isnan(x)]
    if not v:
        return float("nan"), float("nan"), 0
    m = sum(v) / len(v)
    se = (sum((x - m) ** 2 for x in v) / (len(v) - 1)) ** 0.5 / len(v) ** 0.5 if len(v) > 1 else float("nan")
    return m, se, len(v)


def run_values(path):
    out = {}
    with h5py.File(path, "r") as f:
        obs = f["observers"]
        out["p_rest"] = float(obs["p_rest/p"][-1])
        out["p_reduce"] = float(obs["p_reduce/p"][-1])
        for phase in PHASES:
            p = obs[f"p_shake_{phase}/p"][()]
            out[f"p_shake_{phase}"] = float(np.nanmean(p[int(SHAKE_FROM * len(p)):]))
        d_large = 2.0 * float(f["final_state/radius"][()].max())
        zones = obs["flow_field/zones"]
        transport = zones["transport_large"][()]
        count = zones["count_large"][()]
        samples = float(obs["flow_field/samples"][()])
        for name, s in GROUPS.items():
            # Σ v_z over the group's large particles, per sample, in d_L/s; and per particle, in mm/s
            t = float(transport[s].sum())
            n = float(count[s].sum()) / samples
            out[f"transport_{name}"] = t / d_large
            out[f"vz_{name}"] = 1e3 * t / n if n > 0 else float("nan")
    return out


def main(directory):
    runs = collections.defaultdict(list)
    for path in sorted(pathlib.Path(directory).glob("*.h5")):
        m = re.fullmatch(r"(.+)_s(\d+)\.h5", path.name)
        if m:
            runs[m.group(1)].append(run_values(path))
    keys = ["p_rest", "p_reduce"] + [f"p_shake_{p}" for p in PHASES]
    print("| config | seeds | " + " | ".join(keys) + " |")
    print("|---" * (len(keys) + 2) + "|")
    for config, values in runs.items():
        cells = []
        for k in keys:
            m, se, _ = mean_se([v[k] for v in values])
            cells.append(f"{m:.3f} ± {se:.3f}")
        print(f"| {config} | {len(values)} | " + " | ".join(cells) + " |")
    print()
    print("vertical transport of the large particles during shaking, all phases: Σ v_z / d_L (1/s)"
          " and the mean v_z per large particle (mm/s), by distance to the nearest side")
    print("| config | " + " | ".join(f"{g} Σv_z/d_L | {g} v_z" for g in GROUPS) + " |")
    print("|---" * (2 * len(GROUPS) + 1) + "|")
    for config, values in runs.items():
        cells = []
        for g in GROUPS:
            for k, fmt in ((f"transport_{g}", "{:.3f} ± {:.3f}"), (f"vz_{g}", "{:.2f} ± {:.2f}")):
                m, se, _ = mean_se([v[k] for v in values])
                cells.append(fmt.format(m, se))
        print(f"| {config} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
