"""Spread a batch (trials, parameter points) over every visible device with a 1-D jax.sharding mesh.

Batched programs stay `jit(vmap(...))`; their inputs are placed with the leading (batch) axis split
over a mesh axis "batch", and XLA partitions the computation. The batch is padded to a multiple of
the device count by repeating its last element; results are trimmed back, so a sharded run equals
the single-device run element for element. Started under `jax.distributed` (JAX_COORDINATOR_ADDRESS
set), the mesh spans the devices of every host.
"""
from __future__ import annotations

import os

import jax
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec


def initialize_distributed() -> None:
    """Join a multi-host run when the launcher set JAX_COORDINATOR_ADDRESS (else do nothing)."""
    if os.environ.get("JAX_COORDINATOR_ADDRESS") and not jax.distributed.is_initialized():
        jax.distributed.initialize()


def batch_mesh() -> Mesh | None:
    """A mesh over all devices along axis "batch"; None with a single device."""
    devices = jax.devices()
    return Mesh(np.array(devices), ("batch",)) if len(devices) > 1 else None


def padded_size(n: int, mesh: Mesh | None) -> int:
    k = 1 if mesh is None else mesh.devices.size
    return -(-n // k) * k


def pad(tree, n: int):
    """Repeat the last element along axis 0 so every leaf has n rows."""
    def one(a):
        a = np.asarray(a) if not isinstance(a, jax.Array) else a
        extra = n - a.shape[0]
        if extra <= 0:
            return a
        return jax.numpy.concatenate([a, jax.numpy.repeat(a[-1:], extra, axis=0)])
    return jax.tree.map(one, tree)


def shard(tree, mesh: Mesh | None):
    """Place every leaf with its leading axis split over the mesh (no-op without a mesh)."""
    if mesh is None:
        return tree
    sharding = NamedSharding(mesh, PartitionSpec("batch"))
    return jax.tree.map(lambda a: jax.device_put(a, sharding), tree)


def shard_batch(tree, mesh: Mesh | None = None):
    """Pad the batch to a multiple of the device count and shard it; returns (tree, original size)."""
    mesh = batch_mesh() if mesh is None else mesh
    n = jax.tree.leaves(tree)[0].shape[0]
    return shard(pad(tree, padded_size(n, mesh)), mesh), n
