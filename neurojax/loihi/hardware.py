"""Loihi hardware presets: frozen dataclasses loaded from configs/loihi2.toml or configs/loihi1.toml.

Every constant of the resource, partition, energy and latency model lives in a preset file with its
source in a trailing comment; `sources(path)` reads those comments back so reports can print them.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

from neurojax.engine import config
from neurojax.engine.config import choices, rng

PRESETS = ("loihi2", "loihi1")
ENCODINGS = ("sparse", "dense")


@dataclasses.dataclass(frozen=True)
class ChipSpec:
    """Chip and board geometry and the static power of one chip."""

    cores_per_chip: int = dataclasses.field(metadata=rng(1))
    usable_cores_per_chip: int = dataclasses.field(metadata=rng(1))
    chips_per_board: int = dataclasses.field(metadata=rng(1))
    cores_per_tile: int = dataclasses.field(metadata=rng(1))
    mesh_cols: int = dataclasses.field(metadata=rng(1))
    chip_hop_cores: int = dataclasses.field(metadata=rng(0))
    static_power_w: float = dataclasses.field(metadata=rng(0))


@dataclasses.dataclass(frozen=True)
class CoreSpec:
    """Per-neurocore limits the partitioner must respect."""

    max_neurons: int = dataclasses.field(metadata=rng(1))
    syn_mem_words: int = dataclasses.field(metadata=rng(1))
    max_fanin_axons: int = dataclasses.field(metadata=rng(1))
    max_fanout_axons: int = dataclasses.field(metadata=rng(1))


@dataclasses.dataclass(frozen=True)
class SynapseSpec:
    """Synaptic-memory cost model: blocks of synapses per input axon, each with a header."""

    word_bits: int = dataclasses.field(metadata=rng(1))
    weight_bits: int = dataclasses.field(metadata=rng(1))
    header_bits: int = dataclasses.field(metadata=rng(0))
    block_synapses: int = dataclasses.field(metadata=rng(1))
    sparse_index_bits: int = dataclasses.field(metadata=rng(0))
    axon_words: int = dataclasses.field(metadata=rng(0))


@dataclasses.dataclass(frozen=True)
class EnergySpec:
    """Dynamic energy per operation, pJ."""

    synop_pj: float = dataclasses.field(metadata=rng(0))
    update_active_pj: float = dataclasses.field(metadata=rng(0))
    update_inactive_pj: float = dataclasses.field(metadata=rng(0))
    spike_pj: float = dataclasses.field(metadata=rng(0))
    hop_pj: float = dataclasses.field(metadata=rng(0))


@dataclasses.dataclass(frozen=True)
class TimeSpec:
    """Serial time per operation and barrier synchronisation, ns."""

    synop_ns: float = dataclasses.field(metadata=rng(0))
    update_active_ns: float = dataclasses.field(metadata=rng(0))
    update_inactive_ns: float = dataclasses.field(metadata=rng(0))
    spike_ns: float = dataclasses.field(metadata=rng(0))
    barrier_base_ns: float = dataclasses.field(metadata=rng(0))
    barrier_per_tile_ns: float = dataclasses.field(metadata=rng(0))


@dataclasses.dataclass(frozen=True)
class CalibrationSpec:
    """The public Loihi 2 PilotNet measurements the free factors are calibrated against."""

    pilotnet_cores: int = dataclasses.field(metadata=rng(1))
    pilotnet_step_us: float = dataclasses.field(metadata=rng(0))
    pilotnet_dynamic_w: float = dataclasses.field(metadata=rng(0))
    pilotnet_sdnn_step_ms: float = dataclasses.field(metadata=rng(0))
    pilotnet_input_values: int = dataclasses.field(metadata=rng(1))


@dataclasses.dataclass(frozen=True)
class MappingSpec:
    """How neurojax connections without a Lava twin are compiled (Lava Sparse culls zeros, Dense not)."""

    blocksum: str = dataclasses.field(metadata=choices(*ENCODINGS))
    conv2d: str = dataclasses.field(metadata=choices(*ENCODINGS))


@dataclasses.dataclass(frozen=True)
class ActivitySpec:
    """Activity assumed for populations and inputs that a recorded run does not cover."""

    default_rate: float = dataclasses.field(metadata=rng(0, 1))


@dataclasses.dataclass(frozen=True)
class Hardware:
    """A complete Loihi preset."""

    name: str
    chip: ChipSpec
    core: CoreSpec
    synapse: SynapseSpec
    energy: EnergySpec
    time: TimeSpec
    calibration: CalibrationSpec
    mapping: MappingSpec
    activity: ActivitySpec


def preset_path(name_or_path: str | Path) -> Path:
    """The TOML file of a preset name ("loihi2", "loihi1") or a path given as is."""
    if str(name_or_path) in PRESETS:
        return config.config_dir() / f"{name_or_path}.toml"
    path = Path(name_or_path)
    if not path.is_file():
        raise FileNotFoundError(f"hardware preset {name_or_path!r}: not a file; presets: {', '.join(PRESETS)}")
    return path


def load_hardware(name_or_path: str | Path = "loihi2", overrides: tuple[str, ...] = ()) -> Hardware:
    """Load and validate a hardware preset (raises ConfigError naming a bad key)."""
    return config.load(preset_path(name_or_path), Hardware, overrides)


def sources(name_or_path: str | Path = "loihi2") -> dict[str, str]:
    """Dotted key -> "value  (source)": each value with the comment written after it in the preset."""
    out, section = {}, ""
    for line in preset_path(name_or_path).read_text().splitlines():
        text = line.strip()
        if text.startswith("[") and text.endswith("]"):
            section = text[1:-1] + "."
        elif "=" in text and not text.startswith("#"):
            key, rest = (x.strip() for x in text.split("=", 1))
            value, _, note = (x.strip() for x in rest.partition("#"))
            out[section + key] = f"{value}  ({note})" if note else value
    return out
