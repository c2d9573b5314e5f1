"""neurojax: Loihi 2 bit-exact spiking networks in JAX, from neurons to a robot pipeline."""
from neurojax.connections import (AllToAll, AllToOne, BlockSum, Conv2d, Convolution, Dense, OneToAll,
                                  OneToOne, Sparse)
from neurojax.kernels import multipeak_kernel, selective_kernel
from neurojax.network import Connect, Network, NetworkSpec, build, run
from neurojax.neurons import LIF, LIFRefractory, LIFReset, NeuronSpec

__all__ = ["AllToAll", "AllToOne", "BlockSum", "Conv2d", "Connect", "Convolution", "Dense", "LIF",
           "LIFRefractory", "LIFReset", "Network", "NetworkSpec", "NeuronSpec", "OneToAll", "OneToOne",
           "Sparse", "build", "multipeak_kernel", "run", "selective_kernel"]
