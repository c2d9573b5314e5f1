"""Loihi neuron models with Lava's parameter names, in two numerics (fixed and float)."""
from neurojax.engine.neurons.spec import LIF, LIFRefractory, LIFReset, NeuronSpec

__all__ = ["LIF", "LIFReset", "LIFRefractory", "NeuronSpec"]
