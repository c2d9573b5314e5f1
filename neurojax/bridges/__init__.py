"""Bridges to other tools: NIR graphs out and in, Lava (lava-dl netx HDF5 and Lava process scripts) out.

`from_nir` lives here, not at the package root: the root re-exports only the engine's API.
"""
from neurojax.bridges.nir_graph import from_nir, to_nir

__all__ = ["from_nir", "to_nir"]
