"""Summarise the Fig. 7 mechanism runs (data/samples/mechanism_*.toml): p by the height rule at
rest, at the end of the reduce stage, and during shaking at four fixed phases, and the vertical
transport of the large particles by distance to the side walls, as mean ± standard error over
the seeds of each config (mean v_z of a group of zones relative to the species' mean over
all zones, which removes what sampling the bed's collective motion at 20 phases leaves).

    python3 data/analysis/mechanism_summary.py RUN_DIR

RUN_DIR holds run files named CONFIG_sSEED.h5 (CONFIG: the sample file's name without .toml),
as the loop in docs/physics-findings.md writes them; a CONFIG_detail file counts as further seeds
of CONFIG (the same model and protocol with more observers), and only it feeds the phase scan
and the profiles. Needs h5py and numpy.
"""

import collections
import math
import pathlib
import re
import sys
import warnings

import h5py
import numpy as np

# p during shaking: the mean over the last half of the shake's cycles (sampled once per cycle)
SHAKE_FROM = 0.5
PHASES = (0, 90, 180, 270)
# the phase scan (observer p_scan, 24 samples per cycle)
SCAN_BINS = 24
# zones of the flow field's distance to the nearest side (cells of 1 d_L): zone 0 is the layer
# at the walls, zones 1-2 the ring inside it, zones >= 3 the centre (the tube is 10.5 d_L wide)
GROUPS = {"wall": slice(0, 1), "ring": slice(1, 3), "centre": slice(3, None), "all": slice(None)}



def stage(f, name):
    """start_s, end_s and frequency_hz of the stage `name` from the stage log, in either layout
    of docs/hdf5-layout.md: parallel 1-D datasets, or one group of attributes per stage."""
    log = f["stages"]
    keys = ("start_s", "end_s", "frequency_hz")
    if isinstance(log.get("name"), h5py.Dataset):
        names = [n.decode() if isinstance(n, bytes) else str(n) for n in log["name"][()]]
        k = names.index(name)
        return {key: float(log[key][k]) for key in keys}
    g = next(g for g in log.values() if g.attrs["name"] == name)
    return {key: float(g.attrs[key]) for key in keys}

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
        d_large = 2.0 * float(f["final_state/radius"][()].max())
        # centre of mass of the large minus that of the small particles at rest, in d_L
        # (the segregation observer writes heights in d_L)
        com = obs["p_rest/centre_of_mass_large"]
        assert com.attrs["units"] in ("d_L", b"d_L"), com.attrs["units"]
        out["dcom_rest"] = float(com[-1] - obs["p_rest/centre_of_mass_small"][-1])
        if "profiles" in obs:
            g = obs["profiles"]
            out["profile_height"] = g["height"][()]
            for name in ("density_large", "density_small", "temperature_horizontal_large",
                         "temperature_horizontal_small", "temperature_vertical_large", "temperature_vertical_small"):
                out[f"profile_{name}"] = g[name][()]
        for phase in PHASES:
            p = obs[f"p_shake_{phase}/p"][()]
            out[f"p_shake_{phase}"] = float(np.nanmean(p[int(SHAKE_FROM * len(p)):]))
        if "p_scan" in obs:
            # p at 24 phases per cycle: bin by the phase of the shake stage's drive
            shake = stage(f, "shake")
            start, freq = shake["start_s"], shake["frequency_hz"]
            t, p = obs["p_scan/time"][()], obs["p_scan/p"][()]
            late = t >= start + SHAKE_FROM * (shake["end_s"] - start)
            phase = np.round(((t - start) * freq % 1.0) * SCAN_BINS).astype(int) % SCAN_BINS
            for k in range(SCAN_BINS):
                sel = late & (phase == k)
                out[f"scan_{k}"] = float(np.nanmean(p[sel])) if sel.any() else float("nan")
        zones = obs["flow_field/zones"]
        samples = float(obs["flow_field/samples"][()])
        for species in ("large", "small"):
            transport = zones[f"transport_{species}"][()]
            count = zones[f"count_{species}"][()]
            # the bed's collective motion, sampled at 20 phases, leaves a small mean v_z common
            # to every zone; the species' mean over all zones is taken off each group's mean
            overall = float(transport.sum()) / (float(count.sum()) / samples)
            for name, s in GROUPS.items():
                t = float(transport[s].sum())
                n = float(count[s].sum()) / samples
                # mean v_z per particle relative to the species' mean, in mm/s
                out[f"vz_{species}_{name}"] = 1e3 * (t / n - overall) if n > 0 else float("nan")
                # the group's particles' summed vertical transport, in d_L/s, after the same correction
                out[f"transport_{species}_{name}"] = (t - n * overall) / d_large
    return out


def main(directory):
    runs = collections.defaultdict(list)
    for path in sorted(pathlib.Path(directory).glob("*.h5")):
        m = re.fullmatch(r"(.+)_s(\d+)\.h5", path.name)
        if m:
            # a *_detail file is its base file with more observers: the same runs, pooled
            runs[m.group(1).removesuffix("_detail")].append(run_values(path))
    keys = ["p_rest", "dcom_rest", "p_reduce"] + [f"p_shake_{p}" for p in PHASES]
    print("| config | seeds | " + " | ".join(keys) + " |")
    print("|---" * (len(keys) + 2) + "|")
    for config, values in runs.items():
        cells = []
        for k in keys:
            m, se, _ = mean_se([v[k] for v in values])
            cells.append(f"{m:.3f} ± {se:.3f}")
        print(f"| {config} | {len(values)} | " + " | ".join(cells) + " |")
    scanned = {c: [x for x in v if "scan_0" in x] for c, v in runs.items() if any("scan_0" in x for x in v)}
    if scanned:
        print()
        print("p by the height rule during shaking, by the plate's phase (degrees; 0 = upward zero crossing)")
        print("| phase | " + " | ".join(f"{c} ({len(v)} seeds)" for c, v in scanned.items()) + " |")
        print("|---" * (len(scanned) + 1) + "|")
        for k in range(SCAN_BINS):
            cells = []
            for values in scanned.values():
                m, se, _ = mean_se([v[f"scan_{k}"] for v in values])
                cells.append(f"{m:.3f} ± {se:.3f}")
            print(f"| {k * 360 // SCAN_BINS} | " + " | ".join(cells) + " |")
    profiled = {c: [x for x in v if "profile_height" in x] for c, v in runs.items()
                if any("profile_height" in x for x in v)}
    for config, values in profiled.items():
        print()
        print(f"profiles during shaking (all phases), {config}, mean over {len(values)} seeds: n in 1/d_L,"
              " T per degree of freedom in m_L g d_L")
        names = ["density_large", "density_small", "temperature_horizontal_large", "temperature_horizontal_small",
                 "temperature_vertical_large", "temperature_vertical_small"]
        print("| height (d_L) | " + " | ".join(names) + " |")
        print("|---" * (len(names) + 1) + "|")
        height = values[0]["profile_height"]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN bins stay NaN
            mean = {n: np.nanmean([v[f"profile_{n}"] for v in values], axis=0) for n in names}
        for k in range(0, len(height), 2):
            if mean["density_large"][k] + mean["density_small"][k] < 0.5:
                continue
            print(f"| {height[k]:.3f} | " + " | ".join(f"{mean[n][k]:.3g}" for n in names) + " |")
    for species in ("large", "small"):
        print()
        print(f"vertical motion of the {species} particles during shaking (all phases), by distance to the"
              " nearest side: mean v_z per particle relative to the species' mean (mm/s), and the"
              " group's summed transport (d_L/s)")
        print("| config | " + " | ".join(f"{g} v_z | {g} Σ" for g in GROUPS if g != "all") + " |")
        print("|---" * (2 * len(GROUPS) - 1) + "|")
        for config, values in runs.items():
            cells = []
            for g in GROUPS:
                if g == "all":
                    continue
                for k, fmt in ((f"vz_{species}_{g}", "{:+.2f} ± {:.2f}"), (f"transport_{species}_{g}", "{:+.1f} ± {:.1f}")):
                    m, se, _ = mean_se([v[k] for v in values])
                    cells.append(fmt.format(m, se))
            print(f"| {config} | " + " | ".join(cells) + " |")

if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
