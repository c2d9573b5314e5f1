"""Spiking socket classifier: the paper's SCNN, deployed in Loihi fixed point.

Pipeline use: `load_deployed(input_name)` gives the populations and connections to add to a
NetworkSpec (gated 40x40 field -> `cls_in` relay -> ... -> `cls_out`, 4 neurons in SOCKETS order,
7 steps latency); `classify(events40)` runs the fixed network alone. See docs/classifier.md.
"""
from neurojax.paper.classifier.deploy import (LATENCY, Deployed, Weights, classify, classify_batch, export,
                                              float_params, load_deployed, load_weights, run_fixed, save,
                                              standalone_spec)
from neurojax.paper.classifier.scnn import SCNN, ModelConfig, spike

__all__ = ["LATENCY", "Deployed", "Weights", "classify", "classify_batch", "export", "float_params",
           "load_deployed", "load_weights", "run_fixed", "save", "standalone_spec", "SCNN", "ModelConfig", "spike"]
