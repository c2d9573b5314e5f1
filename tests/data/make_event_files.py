"""Make the small event files of tests/test_event_files.py: the CPU rig's home pose, seed 0, written by neurojax.

Usage: python tests/data/make_event_files.py   (needs neurojax[events]; writes home_cpu_seed0.raw, 6 bins as
EVT3, and home_cpu_seed0.aedat4, its first bin, beside this script)
"""
from pathlib import Path

import jax
import numpy as np

from neurojax.bridges import event_files
from neurojax.experiments import home_pose as home

HERE = Path(__file__).parent


def main() -> None:
    rig = home.load_rig("rig_cpu.toml")
    start, advance = home.home_stream(rig, counts=True)
    _, (counts, _) = advance(start(jax.random.PRNGKey(0)), 6)
    counts = np.asarray(counts)
    sensor = (counts.shape[2], counts.shape[1])
    for name, bins in (("home_cpu_seed0.raw", counts), ("home_cpu_seed0.aedat4", counts[:1])):
        n = event_files.write_events(HERE / name, [bins], rig.dvs.bin_ms, sensor)
        print(f"{name}: {n} events, {(HERE / name).stat().st_size} bytes, per bin {bins.sum(axis=(1, 2)).tolist()}")


if __name__ == "__main__":
    main()
