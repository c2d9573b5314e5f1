"""neurojax: Loihi 2 bit-exact spiking networks in JAX, from neurons to a robot pipeline."""
from importlib import metadata as _metadata
from importlib import util as _util
from pathlib import Path as _Path

try:
    __version__ = _metadata.version("neurojax")
except _metadata.PackageNotFoundError:  # a source tree on sys.path, not installed
    __version__ = "unknown"


def _check_robot_package() -> None:
    """Fail clearly if another distribution's top-level `robot` (e.g. Robot Framework) hides ours."""
    spec = _util.find_spec("robot")
    if spec is None or spec.origin is None:
        raise ImportError("neurojax's `robot` package is missing; reinstall neurojax")
    init = _Path(spec.origin)
    if "NEUROJAX_WORLD = True" not in init.read_text(errors="replace"):
        raise ImportError(
            f"the top-level package `robot` at {init.parent} is not neurojax's world package (another "
            "distribution, such as Robot Framework, installs a package of the same name); install neurojax "
            "in a virtual environment without it")


_check_robot_package()

from neurojax.engine.connections import (AllToAll, AllToOne, BlockSum, Conv2d, Convolution, Dense, OneToAll,
                                  OneToOne, Sparse)
from neurojax.engine.kernels import multipeak_kernel, selective_kernel
from neurojax.engine.network import Connect, Network, NetworkSpec, build, run
from neurojax.engine.neurons import LIF, LIFRefractory, LIFReset, NeuronSpec

__all__ = ["__version__", "AllToAll", "AllToOne", "BlockSum", "Conv2d", "Connect", "Convolution", "Dense", "LIF",
           "LIFRefractory", "LIFReset", "Network", "NetworkSpec", "NeuronSpec", "OneToAll", "OneToOne",
           "Sparse", "build", "from_nir", "multipeak_kernel", "run", "selective_kernel", "to_nir"]


def __getattr__(name: str):
    """`neurojax.from_nir` and `neurojax.to_nir`, loaded on first use: the NIR bridge sits above the
    engine (neurojax/bridges/), so importing neurojax does not import it."""
    if name in ("from_nir", "to_nir"):
        from neurojax.bridges import nir_graph
        return getattr(nir_graph, name)
    raise AttributeError(f"module 'neurojax' has no attribute {name!r}")
