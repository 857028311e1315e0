"""Print every attribute and dataset of a granseg HDF5 file, with units, using plain h5py."""
import sys

import h5py

with h5py.File(sys.argv[1], "r") as f:
    for key, value in f.attrs.items():  # file attributes: str, float, int, or numpy array
        print(f"@{key} = {value!r}")

    def show(name, obj):
        if isinstance(obj, h5py.Dataset):
            values = obj[()]  # a numpy array in C (row-major) order
            print(f"/{name}: {values.dtype} {values.shape} [{obj.attrs['units']}]")

    f.visititems(show)
