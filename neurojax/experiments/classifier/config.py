"""The classifier's config schema: configs/classifier.toml -> frozen `ClassifierConfig`."""
from __future__ import annotations

import dataclasses
from pathlib import Path

from neurojax.engine import config as nconfig
from neurojax.experiments.classifier.data import DataConfig
from neurojax.paper.classifier.scnn import ModelConfig
from neurojax.engine.config import rng


@dataclasses.dataclass(frozen=True)
class TrainConfig:
    """SLAYER-style training ([train]); paper: Adam, lr 1e-3, batch 16 (100 epochs on real data)."""
    seed: int = dataclasses.field(default=0, metadata=rng(0, 99))
    epochs: int = dataclasses.field(default=15, metadata=rng(1, 10000))
    n_train: int = dataclasses.field(default=1280, metadata=rng(4, 10_000_000))  # samples, 4 per scene
    batch: int = dataclasses.field(default=16, metadata=rng(1, 4096))
    lr: float = dataclasses.field(default=1e-3, metadata=rng(0.0, 1.0))
    lr_final: float = dataclasses.field(default=1e-3, metadata=rng(0.0, 1.0))  # cosine decay lr -> lr_final
    true_rate: float = dataclasses.field(default=0.5, metadata=rng(0.0, 1.0))   # target output spike rates
    false_rate: float = dataclasses.field(default=0.02, metadata=rng(0.0, 1.0))
    shift_px: int = dataclasses.field(default=2, metadata=rng(0, 20))        # per-batch random shift, +-
    dropout: float = dataclasses.field(default=0.1, metadata=rng(0.0, 1.0))  # per-batch event dropout U(0, d)
    cache_dir: str = ""   # memoise generated scenes here ("" = no cache)
    init_weights: str = ""  # start from these deployed weights (.npz, dequantised) instead of PRNGKey(seed)


@dataclasses.dataclass(frozen=True)
class EvalConfig:
    """Held-out evaluation ([eval]): scenes with seeds from data.HELD_OUT_BASE, never trained on."""
    seed: int = dataclasses.field(default=0, metadata=rng(0, 99))
    n_test: int = dataclasses.field(default=256, metadata=rng(4, 10_000_000))  # samples, 4 per scene
    batch: int = dataclasses.field(default=32, metadata=rng(1, 4096))


@dataclasses.dataclass(frozen=True)
class ClassifierConfig:
    """configs/classifier.toml."""
    model: ModelConfig = dataclasses.field(default_factory=ModelConfig)
    data: DataConfig = dataclasses.field(default_factory=DataConfig)
    train: TrainConfig = dataclasses.field(default_factory=TrainConfig)
    eval: EvalConfig = dataclasses.field(default_factory=EvalConfig)


def load_config(path: str | Path | None = None, overrides=()) -> ClassifierConfig:
    """Load configs/classifier.toml (or `path`) with dotted `key=value` overrides, validated."""
    path = Path(path) if path else nconfig.config_dir() / "classifier.toml"
    cfg = nconfig.load(path, ClassifierConfig, overrides)
    if any(c < 1 for c in cfg.model.channels):
        raise nconfig.ConfigError(f"{path}: model.channels = {cfg.model.channels} must be positive")
    if cfg.model.size % 4:
        raise nconfig.ConfigError(f"{path}: model.size = {cfg.model.size} must be a multiple of 4 (two 2x2 pools)")
    return cfg
