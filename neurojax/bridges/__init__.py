"""Bridges between neurojax and other tools' formats: recorded event files (`event_files`)."""
from neurojax.bridges.event_files import (Binned, EventFileOptions, Recording, bin_events, counts, file_stream,
                                          load_binned, read_events, write_events)

__all__ = ["Binned", "EventFileOptions", "Recording", "bin_events", "counts", "file_stream", "load_binned",
           "read_events", "write_events"]
