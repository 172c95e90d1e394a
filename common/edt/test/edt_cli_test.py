#!/usr/bin/python3
"""Script test of `ilotctl edt`: random grids against SciPy, and the error exits.

Usage: edt_cli_test.py PATH/TO/ilotctl. Exits 77 (CTest skip) without numpy/scipy.
"""
import os
import subprocess
import sys
import tempfile

try:
    import numpy as np
    from scipy import ndimage
except ImportError:
    print("numpy/scipy not available: skipped")
    sys.exit(77)

ILOTCTL = sys.argv[1]


def run(*args):
    return subprocess.run([ILOTCTL, "edt", *args], capture_output=True, text=True)


def reference(grid, weights, periodic):
    """SciPy EDT; periodic axes handled by tiling the grid three times and taking the middle."""
    tiled = grid
    for axis, wrap in enumerate(periodic):
        if wrap:
            tiled = np.concatenate([tiled, tiled, tiled], axis=axis)
    dist = ndimage.distance_transform_edt(tiled == 0, sampling=weights)
    index = tuple(slice(n, 2 * n) if wrap else slice(None)
                  for n, wrap in zip(grid.shape, periodic))
    return dist[index]


def main():
    rng = np.random.default_rng(42)
    failures = 0
    with tempfile.TemporaryDirectory() as tmp:
        grid_path = os.path.join(tmp, "grid.npy")
        dist_path = os.path.join(tmp, "dist.npy")
        for rank in range(1, 6):
            for trial in range(3):
                shape = tuple(int(n) for n in rng.integers(2, 12 if rank < 4 else 7, size=rank))
                grid = rng.random(shape) < (0.02, 0.1, 0.4)[trial]
                grid.flat[rng.integers(grid.size)] = True
                weights = [float(w) for w in rng.choice([1.0, 2.0, 0.5], size=rank)]
                periodic = [bool(p) for p in rng.integers(0, 2, size=rank)]
                np.save(grid_path, grid.astype(np.uint8) if trial % 2 else grid)
                r = run("--in", grid_path, "--out", dist_path,
                        "--weights", ",".join(str(w) for w in weights),
                        "--periodic", ",".join(str(int(p)) for p in periodic))
                if r.returncode != 0:
                    print("FAIL exit", r.returncode, r.stderr, shape)
                    failures += 1
                    continue
                dist = np.load(dist_path)
                want = reference(grid, weights, periodic)
                err = float(np.abs(dist - want).max())
                if dist.dtype != np.float32 or dist.shape != grid.shape or err > 1e-4:
                    print("FAIL", shape, weights, periodic, dist.dtype, err)
                    failures += 1
        bad = {
            "float.npy": np.zeros((3, 3), np.float32),
            "fortran.npy": np.asfortranarray(np.ones((3, 4), np.uint8)),
            "rank7.npy": np.ones((1, 1, 1, 1, 1, 1, 2), np.uint8),
            "free.npy": np.zeros((4, 4), np.uint8),
        }
        for name, array in bad.items():
            path = os.path.join(tmp, name)
            np.save(path, array)
            r = run("--in", path, "--out", dist_path)
            if r.returncode == 0 or name not in r.stderr:
                print("FAIL: expected a clear error for", name, r.returncode, r.stderr)
                failures += 1
        r = run("--in", os.path.join(tmp, "missing.npy"), "--out", dist_path)
        if r.returncode == 0:
            print("FAIL: missing input accepted")
            failures += 1
    print("failures:", failures)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
