"""Frozen dataclasses as pytrees: the named fields are leaves, every other field is static.

Static fields are compared by identity, so they may hold anything (specs, configs, numpy tables,
MuJoCo models): two instances share a compiled program exactly when they share those objects.
Passing such an object to `jax.jit` as an ordinary argument then traces its arrays (no constants
folded into the program) and keys the compilation on its static part.
"""
from __future__ import annotations

import dataclasses
import hashlib

import jax
import numpy as np


class Static:
    """A tuple of static values compared element-wise by identity (hashable whatever it holds)."""

    __slots__ = ("values",)

    def __init__(self, values):
        self.values = tuple(values)

    def __eq__(self, other):
        return (isinstance(other, Static) and len(self.values) == len(other.values)
                and all(a is b for a, b in zip(self.values, other.values)))

    def __hash__(self):
        return hash(tuple(map(id, self.values)))


def dataclass(data: tuple[str, ...]):
    """Register a frozen dataclass as a pytree with `data` fields as children (decorator)."""
    def register(cls):
        names = tuple(f.name for f in dataclasses.fields(cls))
        unknown = set(data) - set(names)
        if unknown:
            raise TypeError(f"{cls.__name__}: no fields {sorted(unknown)}")
        static = tuple(n for n in names if n not in data)

        def flatten_with_keys(x):
            return [(jax.tree_util.GetAttrKey(k), getattr(x, k)) for k in data], Static(getattr(x, k) for k in static)

        def flatten(x):
            return [getattr(x, k) for k in data], Static(getattr(x, k) for k in static)

        def unflatten(aux, children):
            obj = object.__new__(cls)
            for k, v in (*zip(data, children), *zip(static, aux.values)):
                object.__setattr__(obj, k, v)
            return obj

        jax.tree_util.register_pytree_with_keys(cls, flatten_with_keys, unflatten, flatten)
        return cls
    return register


def program_key(fn, *args) -> str:
    """A digest of the program `fn(*args)` compiles to: the jaxpr, its constants, and the tree
    structure, shapes and dtypes of the arguments' leaves (pytrees of this module count by their
    leaves only, not by the identity of their static part).

    Arguments with equal keys run the same program: one's compiled `fn` with the other's leaves
    gives the other's results, so such arguments can share a compilation or be stacked and vmapped.
    """
    closed = jax.make_jaxpr(fn)(*args)
    h = hashlib.sha256()
    for leaf, path in ((a, jax.tree_util.keystr(p)) for p, a in jax.tree_util.tree_flatten_with_path(args)[0]):
        h.update(f"{path}:{np.shape(leaf)}:{jax.numpy.result_type(leaf)};".encode())
    h.update(str(closed.jaxpr).encode())
    for c in closed.consts:
        a = np.asarray(c)
        h.update(f"{a.shape}{a.dtype}".encode() + a.tobytes())
    return h.hexdigest()[:16]
