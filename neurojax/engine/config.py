"""TOML configs loaded into frozen dataclasses, validated before anything is traced.

A config section is a frozen dataclass. Fields may carry a range with `field(..., metadata=rng(lo, hi))`
or a set of choices with `metadata=choices(...)`. `load(path, Schema, overrides)` raises a
`ConfigError` naming the file, the dotted key and the allowed values for an unknown key, a missing
value, a wrong type or an out-of-range number; a section whose values must agree with each other defines
`problems(self) -> {field: why}` (dotted fields reach into sub-tables), checked the same way. A file may
start with `extends = "base.toml"` (beside it, else a shipped config) and then list only the values it
changes.
"""
from __future__ import annotations

import dataclasses
import tomllib
from importlib import resources
import types
import typing
from pathlib import Path
from typing import Any, TypeVar

T = TypeVar("T")


class ConfigError(ValueError):
    """A config value is unknown, missing, mistyped or out of range."""


def rng(lo: float | None = None, hi: float | None = None) -> dict:
    """Field metadata: the value (or every element of a list value) must lie in [lo, hi]."""
    return {"range": (lo, hi)}


def choices(*allowed: str) -> dict:
    """Field metadata: the value must be one of `allowed`."""
    return {"choices": allowed}


def _where(src: str, key: str) -> str:
    return f"{src}: {key}" if src else key


def _check_scalar(value: Any, typ: Any, meta: dict, src: str, key: str) -> Any:
    if typ is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{_where(src, key)} must be true or false, got {value!r}")
        return value
    if typ is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{_where(src, key)} must be an integer, got {value!r}")
    elif typ is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{_where(src, key)} must be a number, got {value!r}")
        value = float(value)
    elif typ is str:
        if not isinstance(value, str):
            raise ConfigError(f"{_where(src, key)} must be a string, got {value!r}")
    lo, hi = meta.get("range", (None, None))
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        raise ConfigError(f"{_where(src, key)} = {value!r} is outside the allowed range {lo}..{hi}")
    if "choices" in meta and value not in meta["choices"]:
        raise ConfigError(f"{_where(src, key)} = {value!r}; allowed: {', '.join(meta['choices'])}")
    return value


def _convert(value: Any, typ: Any, meta: dict, src: str, key: str) -> Any:
    origin = typing.get_origin(typ)
    if dataclasses.is_dataclass(typ):
        if not isinstance(value, dict):
            raise ConfigError(f"{_where(src, key)} must be a table, got {value!r}")
        return _build(typ, value, src, key)
    if origin in (tuple, list):
        if not isinstance(value, list):
            raise ConfigError(f"{_where(src, key)} must be a list, got {value!r}")
        args = typing.get_args(typ)
        if origin is tuple and len(args) == 2 and args[1] is Ellipsis:
            args = (args[0],) * len(value)
        elif origin is list:
            args = (args[0],) * len(value)
        if len(args) != len(value):
            raise ConfigError(f"{_where(src, key)} must have {len(args)} elements, got {len(value)}")
        return tuple(_convert(v, a, meta, src, f"{key}[{i}]") for i, (v, a) in enumerate(zip(value, args)))
    if origin in (typing.Union, types.UnionType):
        errors = []
        for a in typing.get_args(typ):
            try:
                return _convert(value, a, meta, src, key)
            except ConfigError as err:
                errors.append(str(err))
        raise ConfigError(errors[-1])
    if typ is Any:
        return value
    return _check_scalar(value, typ, meta, src, key)


def _build(cls: type[T], table: dict, src: str, prefix: str = "") -> T:
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    for k in table:
        if k not in fields:
            raise ConfigError(
                f"{_where(src, prefix + '.' + k if prefix else k)}: unknown key; "
                f"valid keys here: {', '.join(fields)}")
    kwargs = {}
    for name, f in fields.items():
        key = f"{prefix}.{name}" if prefix else name
        if name in table:
            kwargs[name] = _convert(table[name], hints[name], dict(f.metadata), src, key)
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise ConfigError(f"{_where(src, key)}: missing value")
    obj = cls(**kwargs)
    for name, why in (obj.problems() if hasattr(obj, "problems") else {}).items():
        value = obj
        for part in name.split("."):
            value = getattr(value, part)
        raise ConfigError(f"{_where(src, f'{prefix}.{name}' if prefix else name)} = {value!r}: {why}")
    return obj


def _parse_override(text: str) -> tuple[list[str], Any]:
    if "=" not in text:
        raise ConfigError(f"override {text!r} must look like section.key=value")
    key, raw = text.split("=", 1)
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return key.strip().split("."), value


def apply_overrides(table: dict, overrides: list[str] | tuple[str, ...] = ()) -> dict:
    """Return a copy of `table` with dotted `key=value` overrides applied (values parsed as TOML)."""
    table = _deepcopy(table)
    for text in overrides:
        path, value = _parse_override(text)
        node = table
        for part in path[:-1]:
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                raise ConfigError(f"override {text!r}: {part} is not a table")
        node[path[-1]] = value
    return table


def _deepcopy(x: Any) -> Any:
    return {k: _deepcopy(v) for k, v in x.items()} if isinstance(x, dict) else x


def from_dict(cls: type[T], table: dict, src: str = "") -> T:
    """Validate a plain dict against the dataclass schema `cls`."""
    return _build(cls, table, src)


def _merge(base: dict, top: dict) -> dict:
    """`base` with `top`'s values laid over it, tables merged key by key."""
    out = _deepcopy(base)
    for k, v in top.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else _deepcopy(v)
    return out


def read_table(path: str | Path, _seen: tuple[Path, ...] = ()) -> dict:
    """The TOML table of `path` with its `extends` chain resolved (the base first, this file over it)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"config file {path} does not exist")
    try:
        table = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{path}: not valid TOML: {err}") from None
    base = table.pop("extends", None)
    if base is None:
        return table
    if not isinstance(base, str):
        raise ConfigError(f"{path}: extends must be a file name, got {base!r}")
    beside = path.parent / base
    base_path = (beside if beside.is_file() else config_dir() / base).resolve()
    if base_path in _seen or base_path == path.resolve():
        raise ConfigError(f"{path}: extends {base!r} makes a cycle")
    return _merge(read_table(base_path, (*_seen, path.resolve())), table)


def load(path: str | Path, cls: type[T], overrides: list[str] | tuple[str, ...] = ()) -> T:
    """Load and validate the TOML file at `path` (and what it extends) against the dataclass schema `cls`."""
    return _build(cls, apply_overrides(read_table(path), overrides), str(path))


def config_dir() -> Path:
    """The shipped configs: package data `neurojax/configs` when installed, `configs/` in a checkout."""
    package = Path(str(resources.files("neurojax")))
    for cand in (package / "configs", package.parent / "configs"):
        if (cand / "paper.toml").is_file():
            return cand
    raise FileNotFoundError(f"cannot find the shipped configs in {package / 'configs'} or {package.parent / 'configs'}; "
                            "reinstall neurojax")
