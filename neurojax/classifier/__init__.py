"""Spiking socket classifier: the paper's SCNN trained SLAYER-style, deployed in Loihi fixed point.

Pipeline use: `load_deployed(input_name)` gives the populations and connections to add to a
NetworkSpec (gated 40x40 field -> `cls_in` relay -> ... -> `cls_out`, 4 neurons in SOCKETS order,
7 steps latency); `classify(events40)` runs the fixed network alone. See docs/classifier.md.
"""
from neurojax.classifier.config import ClassifierConfig, EvalConfig, TrainConfig, load_config
from neurojax.classifier.data import DataConfig, make_dataset, make_scenes
from neurojax.classifier.deploy import (LATENCY, Deployed, Weights, classify, classify_batch, export,
                                        float_params, load_deployed, load_weights, run_fixed, save,
                                        standalone_spec)
from neurojax.classifier.scnn import SCNN, ModelConfig, spike
from neurojax.classifier import train  # the module (train.train, train.predict_float)

__all__ = [
    "ClassifierConfig", "EvalConfig", "TrainConfig", "load_config", "DataConfig", "make_dataset",
    "make_scenes", "LATENCY", "Deployed", "Weights", "classify", "classify_batch", "export",
    "float_params", "load_deployed", "load_weights", "run_fixed", "save", "standalone_spec", "SCNN",
    "ModelConfig", "spike", "train",
]
