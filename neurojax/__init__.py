"""neurojax: Loihi 2 bit-exact spiking networks in JAX."""
