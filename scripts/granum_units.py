"""The stress unit of a run, for the plots: N/m for disks (2D), N/m^2 for spheres (3D).

cyclic_pure_shear writes the run's dimension to summary.json (parameters.dimension); a directory
without one is taken as 2D, the seed's scene.
"""
import json
import os


def stress_unit(run_dir):
    try:
        with open(os.path.join(run_dir, "summary.json")) as f:
            dimension = json.load(f)["parameters"]["dimension"]
    except (OSError, KeyError, ValueError):
        return "N/m"
    return "N/m" if dimension == 2 else r"N/m$^2$"
