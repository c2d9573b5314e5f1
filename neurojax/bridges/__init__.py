"""Bridges to other tools: recorded event files in and out (`event_files`), NIR graphs out and in
(`nir_graph`), Lava (lava-dl netx HDF5 and Lava process scripts) out (`lava_export`).

`from_nir` lives here, not at the package root: the root re-exports only the engine's API.
"""
from neurojax.bridges.event_files import (Binned, EventFileOptions, Recording, bin_events, counts, file_stream,
                                          load_binned, read_events, write_events)
from neurojax.bridges.nir_graph import from_nir, to_nir

__all__ = ["Binned", "EventFileOptions", "Recording", "bin_events", "counts", "file_stream", "from_nir",
           "load_binned", "read_events", "to_nir", "write_events"]
