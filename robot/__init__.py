"""Robot-side world: socketboard scene, camera, arm and controller."""

NEUROJAX_WORLD = True  # marks this `robot` as neurojax's (neurojax checks for it at import)
