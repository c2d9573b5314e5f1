"""Make tests/data/classifier_set.npz: 64 classifier views (16 scenes x 4 quadrants) from development scene
seeds 900000..900015 (inside the development range, beyond every training set), with the labels and the
shipped weights' predictions. Run from the repository root: python tests/data/make_classifier_set.py"""
from pathlib import Path

import numpy as np

from neurojax.experiments.classifier import config as cconfig
from neurojax.experiments.classifier import data as cdata
from neurojax.paper.classifier import deploy

SEEDS = np.arange(900_000, 900_016)


def main() -> None:
    cfg = cconfig.load_config()
    x, y = cdata.make_dataset(cfg.data, SEEDS)
    pred, _ = deploy.classify_batch(x)
    out = Path(__file__).with_name("classifier_set.npz")
    np.savez_compressed(out, bits=np.packbits(x, axis=-1), shape=np.array(x.shape), labels=y.astype(np.int8),
                        predictions=np.asarray(pred, np.int8), seeds=SEEDS)
    print(f"wrote {out}: {len(y)} views, accuracy {np.mean(pred == y):.3f}")


if __name__ == "__main__":
    main()
