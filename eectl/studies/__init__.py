"""Studies over many runs: robustness to a perturbed plant, parameter sweeps, and their Dask cluster."""
