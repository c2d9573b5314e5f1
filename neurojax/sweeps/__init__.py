"""Sweeps: the resumable record store, parameter scans, tuning and their plots."""
