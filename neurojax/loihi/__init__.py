"""Loihi 2 (and Loihi 1) resource, partition, energy and latency model of any neurojax Network."""
from neurojax.loihi.energy import Activity, Calibration, StepCost, activity, calibrate, step_cost
from neurojax.loihi.hardware import Hardware, load_hardware, sources
from neurojax.loihi.partition import Core, Partition, partition
from neurojax.loihi.report import PAPER, energy_per_trial, format_report, report
from neurojax.loihi.resources import connection_resources, fanout, population_resources, slice_cost

__all__ = ["Activity", "Calibration", "Core", "Hardware", "PAPER", "Partition", "StepCost", "activity",
           "calibrate", "connection_resources", "energy_per_trial", "fanout", "format_report",
           "load_hardware", "partition", "population_resources", "report", "slice_cost", "sources",
           "step_cost"]
