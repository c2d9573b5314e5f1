"""Training and evaluation of the socket classifier on simulated DVS views (SLAYER-style surrogate gradients)."""
from neurojax.experiments.classifier.config import ClassifierConfig, EvalConfig, TrainConfig, load_config
from neurojax.experiments.classifier.data import DataConfig, make_dataset, make_scenes

__all__ = ["ClassifierConfig", "EvalConfig", "TrainConfig", "load_config", "DataConfig", "make_dataset", "make_scenes"]
