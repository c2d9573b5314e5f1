"""Robot-side world: socketboard scene, camera, arm and controller."""
