"""Experiments: the world and the paper's network joined in one environment; home-pose and closed-loop runs, records."""
