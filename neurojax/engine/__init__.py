"""The engine: Loihi 2 bit-exact neurons and connections, networks as pure jitted steps, Lava trace checks."""
