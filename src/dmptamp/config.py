"""Frozen dataclass configs: build from dicts and TOML files, override with ``key=value``.

Each layer defines its own frozen dataclass config with documented defaults (the thesis's values
unless said otherwise). This module holds the shared machinery:

* :func:`from_dict` builds a config from a (nested) mapping, rejecting unknown keys and values of
  the wrong type with a message that lists the valid keys;
* :func:`load_toml` reads a TOML file into a config;
* :func:`apply_overrides` applies ``--set section.key=value`` strings (values parsed as TOML
  literals, so ``0.04``, ``true``, ``"text"`` and ``[1, 2]`` all work; bare words are strings);
* :func:`to_dict` turns a config back into plain data (for reports and artifacts).

A config may implement ``validate(self) -> None`` (raising :class:`ConfigError`); it is called
whenever a config is built here.
"""

from __future__ import annotations

import dataclasses
import os
import tomllib
import types
import typing
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any, TypeVar

from dmptamp.errors import ConfigError

T = TypeVar("T")


def _field_types(cls: type) -> dict[str, Any]:
    hints = typing.get_type_hints(cls)
    return {f.name: hints[f.name] for f in dataclasses.fields(cls) if f.init}


def _coerce(value: Any, tp: Any, where: str) -> Any:
    """Check/convert ``value`` to the annotated type ``tp`` (a small, strict subset of typing)."""
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if tp is Any:
        return value
    if dataclasses.is_dataclass(tp) and isinstance(tp, type):
        if isinstance(value, tp):
            return value
        if not isinstance(value, Mapping):
            raise ConfigError(f"{where}: expected a table, got {value!r}")
        return from_dict(tp, value, where=where)
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        errors = []
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _coerce(value, arg, where)
            except ConfigError as exc:
                errors.append(str(exc))
        raise ConfigError(errors[0] if errors else f"{where}: invalid value {value!r}")
    if origin is typing.Literal:
        if value not in args:
            valid = ", ".join(repr(a) for a in args)
            raise ConfigError(f"{where}: {value!r} is not one of {valid}")
        return value
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{where}: expected a list, got {value!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(v, args[0], f"{where}[{i}]") for i, v in enumerate(value))
        if len(args) != len(value):
            raise ConfigError(f"{where}: expected {len(args)} values, got {len(value)}")
        pairs = enumerate(zip(args, value, strict=True))
        return tuple(_coerce(v, a, f"{where}[{i}]") for i, (a, v) in pairs)
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{where}: expected a number, got {value!r}")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where}: expected an integer, got {value!r}")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: expected true or false, got {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where}: expected a string, got {value!r}")
        return value
    return value


def _validate(cfg: Any) -> None:
    check = getattr(cfg, "validate", None)
    if callable(check):
        check()


def from_dict(cls: type[T], data: Mapping[str, Any], *, where: str = "config") -> T:
    """Build the dataclass ``cls`` from ``data``; unknown keys raise :class:`ConfigError`."""
    types_ = _field_types(cls)
    unknown = sorted(set(data) - set(types_))
    if unknown:
        raise ConfigError(
            f"{where}: unknown key(s) {', '.join(unknown)}; valid keys: {', '.join(types_)}"
        )
    kwargs = {k: _coerce(v, types_[k], f"{where}.{k}") for k, v in data.items()}
    try:
        cfg = cls(**kwargs)
    except TypeError as exc:
        raise ConfigError(f"{where}: {exc}") from None
    _validate(cfg)
    return cfg


def to_dict(cfg: Any) -> dict[str, Any]:
    """Plain-data view of a dataclass config (tuples become lists)."""

    def plain(v: Any) -> Any:
        if dataclasses.is_dataclass(v) and not isinstance(v, type):
            return {f.name: plain(getattr(v, f.name)) for f in dataclasses.fields(v)}
        if isinstance(v, (tuple, list)):
            return [plain(x) for x in v]
        return v

    out = plain(cfg)
    assert isinstance(out, dict)
    return out


def load_toml(cls: type[T], path: str | os.PathLike[str]) -> T:
    """Read a TOML file into the config ``cls``."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConfigError(f"{path}: config file not found") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML ({exc})") from None
    return from_dict(cls, data, where=str(path))


def _parse_value(text: str) -> Any:
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text  # a bare word is taken as a string


def apply_overrides(cfg: T, overrides: Iterable[str]) -> T:
    """Return ``cfg`` with ``section.key=value`` overrides applied (see the module docstring)."""
    data = to_dict(cfg)
    for item in overrides:
        key, sep, raw = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ConfigError(f"--set {item!r}: expected key=value, e.g. pi2.sigma=0.04")
        node: dict[str, Any] = data
        parts = key.split(".")
        for i, part in enumerate(parts):
            if not isinstance(node, dict) or part not in node:
                valid = ", ".join(node) if isinstance(node, dict) else "none"
                prefix = ".".join(parts[:i]) or "config"
                raise ConfigError(f"--set {key}: unknown key {part!r} in {prefix}; valid: {valid}")
            if i == len(parts) - 1:
                node[part] = _parse_value(raw.strip())
            else:
                node = node[part]
    return from_dict(type(cfg), data)


def load_config(
    cls: type[T], path: str | os.PathLike[str] | None = None, overrides: Iterable[str] = ()
) -> T:
    """Defaults of ``cls``, then the TOML file at ``path`` (if any), then ``overrides``."""
    cfg = load_toml(cls, path) if path is not None else cls()
    _validate(cfg)
    return apply_overrides(cfg, overrides)
