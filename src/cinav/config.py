"""Configs that round-trip: one home for turning a frozen config dataclass into a dict and back.

Every part's config (:class:`~cinav.egomotion.pipeline.EgomotionConfig`,
:class:`~cinav.hose.episode.EpisodeConfig`, the places protocols' configs, …) is a frozen
dataclass whose ``__post_init__`` checks its values. :class:`Config` gives it

- ``to_dict()``: plain JSON/YAML-ready values (nested configs as dicts, tuples as lists);
- ``from_dict(d)``: the inverse; an unknown key, a missing nested mapping or a value of the
  wrong kind is a :class:`~cinav.errors.ConfigError` naming the key, and the values go through
  the class's own checks.

:func:`load_config` reads a YAML or JSON file into a config, and :func:`save_config` writes
one atomically, so that ``cinav … --config FILE`` reproduces the run that wrote ``FILE``.
"""

from __future__ import annotations

import dataclasses
import json
import os
import types
import typing
from pathlib import Path
from typing import Any, TypeVar, Union

from cinav.errors import ConfigError

__all__ = [
    "Config",
    "config_from_dict",
    "config_to_dict",
    "load_config",
    "read_mapping",
    "safe_yaml_load",
    "save_config",
]

C = TypeVar("C")

_MAX_CONFIG_BYTES = 1 << 20  # a config is a few hundred bytes; refuse a runaway file


class Config:
    """Mixin for frozen config dataclasses: ``to_dict``/``from_dict`` that round-trip."""

    def to_dict(self) -> dict[str, Any]:
        """The config as plain values (nested configs as dicts, tuples as lists)."""
        return config_to_dict(self)

    @classmethod
    def from_dict(cls: type[C], data: typing.Mapping[str, Any], *, name: str = "config") -> C:
        """Build the config from :meth:`to_dict`'s output (or a subset: the rest default).

        Raises
        ------
        ConfigError
            On an unknown key, a value of the wrong kind, or a value the class's checks refuse;
            the message names the key (``name.key``).
        """
        return config_from_dict(cls, data, name=name)


def config_to_dict(config: Any) -> dict[str, Any]:
    """Plain values of a config dataclass, recursively (tuples become lists)."""
    if not dataclasses.is_dataclass(config) or isinstance(config, type):
        raise ConfigError(f"expected a config dataclass instance, got {type(config).__name__}")
    return {f.name: _plain(getattr(config, f.name)) for f in dataclasses.fields(config)}


def _plain(value: Any) -> Any:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return config_to_dict(value)
    if isinstance(value, (tuple, list)):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if hasattr(value, "item") and callable(value.item) and getattr(value, "ndim", 1) == 0:
        return value.item()  # numpy scalars
    if hasattr(value, "tolist") and callable(value.tolist):
        return value.tolist()
    return value


def config_from_dict(cls: type[C], data: Any, *, name: str = "config") -> C:
    """Build the config dataclass ``cls`` from a mapping (see :meth:`Config.from_dict`)."""
    if not dataclasses.is_dataclass(cls):
        raise ConfigError(f"{name}: {cls!r} is not a config dataclass")
    if not isinstance(data, typing.Mapping):
        raise ConfigError(
            f"{name}: expected a mapping of {cls.__name__} fields, got {type(data).__name__}"
        )
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = [str(k) for k in data if k not in fields]
    if unknown:
        raise ConfigError(
            f"{name}: unknown key(s) {', '.join(sorted(unknown))} for {cls.__name__}; "
            f"expected some of {', '.join(fields)}"
        )
    try:
        hints = typing.get_type_hints(cls)
    except Exception:  # an annotation that does not resolve: take the values as given
        hints = {}
    kwargs = {key: _coerce(hints.get(key), value, f"{name}.{key}") for key, value in data.items()}
    try:
        return cls(**kwargs)
    except ConfigError as exc:  # the class's own checks: say which config (file) it was
        if str(exc).startswith(name):
            raise
        raise ConfigError(f"{name}: {exc}") from None
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{name}: {exc}") from None


def _coerce(hint: Any, value: Any, name: str) -> Any:
    """Turn plain YAML/JSON values back into what the field holds (configs, tuples)."""
    if hint is None:
        return value
    origin = typing.get_origin(hint)
    if origin is Union or (hasattr(types, "UnionType") and origin is types.UnionType):
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        if value is None:
            return None
        for arg in args:  # the first config or tuple member that takes the value
            if (
                isinstance(arg, type)
                and dataclasses.is_dataclass(arg)
                and isinstance(value, typing.Mapping)
            ):
                return config_from_dict(arg, value, name=name)
            if typing.get_origin(arg) is tuple and isinstance(value, (list, tuple)):
                return _coerce(arg, value, name)
        return value
    if dataclasses.is_dataclass(hint) and isinstance(hint, type):
        if isinstance(value, hint):
            return value
        return config_from_dict(hint, value, name=name)
    if origin is tuple and isinstance(value, (list, tuple)):
        targs = typing.get_args(hint)
        if len(targs) == 2 and targs[1] is Ellipsis:
            return tuple(_coerce(targs[0], v, f"{name}[{i}]") for i, v in enumerate(value))
        if targs and len(targs) == len(value):
            return tuple(
                _coerce(a, v, f"{name}[{i}]")
                for i, (a, v) in enumerate(zip(targs, value, strict=True))
            )
        return tuple(value)
    if hint is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)  # YAML's "1" for a float field
    return value


def load_config(path: str | os.PathLike[str], cls: type[C], **overrides: Any) -> C:
    """Read a config of class ``cls`` from a YAML or JSON file, then apply ``overrides``.

    The file holds a mapping of the config's fields (what :func:`save_config` writes); a
    mapping with a single key ``config`` holding that mapping is accepted too, so that a run's
    summary with its config block can be fed back.

    Raises
    ------
    ConfigError
        Naming the file: not found, not readable, not UTF-8, not YAML/JSON, not a mapping,
        or a field the config refuses.
    """
    p = Path(path)
    data = read_mapping(p)
    if set(data) == {"config"} and isinstance(data["config"], typing.Mapping):
        data = dict(data["config"])
    data = {**data, **{k: v for k, v in overrides.items() if v is not None}}
    return config_from_dict(cls, data, name=str(p))


def read_mapping(path: str | os.PathLike[str]) -> dict[str, Any]:
    """A YAML or JSON file's top-level mapping, with a :class:`ConfigError` naming the file."""
    p = Path(path)
    try:
        if p.is_dir():
            raise ConfigError(f"{p}: is a folder; expected a YAML or JSON config file")
        size = p.stat().st_size
        if size > _MAX_CONFIG_BYTES:
            raise ConfigError(f"{p}: {size} bytes; a config file is expected under 1 MiB")
        raw = p.read_bytes()
    except ConfigError:
        raise
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read the config file ({exc.strerror or exc})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(
            f"{p}: expected UTF-8 text, got byte 0x{raw[exc.start]:02x} at offset {exc.start}"
        ) from None
    data: Any
    if p.suffix.lower() == ".json":
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ConfigError(f"{p}: not valid JSON ({exc.msg}, line {exc.lineno})") from None
        except (ValueError, RecursionError) as exc:  # 5000-digit integers, 5000 nested '['
            raise ConfigError(f"{p}: not valid JSON ({_short(exc)})") from None
    else:
        try:
            import yaml
        except ImportError:  # pragma: no cover - pyyaml is a dependency
            raise ConfigError(f"{p}: reading YAML needs PyYAML (pip install pyyaml)") from None
        try:
            data = safe_yaml_load(text)
        except yaml.YAMLError as exc:
            raise ConfigError(f"{p}: not valid YAML ({str(exc).splitlines()[0]})") from None
        except (ValueError, TypeError, RecursionError) as exc:  # bad !!int values and the like
            raise ConfigError(f"{p}: not valid YAML ({exc})") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{p}: expected a mapping of config fields, got {type(data).__name__}")
    return data


#: The most nodes a YAML config or sweep spec may expand to, aliases followed.
MAX_YAML_NODES = 100_000


def safe_yaml_load(text: str, *, max_nodes: int = MAX_YAML_NODES) -> Any:
    """``yaml.safe_load`` that refuses a document expanding to more than ``max_nodes`` nodes.

    ``safe_load`` builds only plain types (no tag executes anything), but a few hundred bytes
    of nested aliases (the "billion laughs") describe billions of nodes, which any later walk
    (a check, an error message) expands. The composed graph's expanded size is counted with
    each alias target counted once per reference (memoised, so the count itself is cheap)
    before anything is constructed. Raises ``yaml.YAMLError``.
    """
    import yaml

    loader = yaml.SafeLoader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        sizes: dict[int, int] = {}

        def expanded(n: Any, depth: int = 0) -> int:
            key = id(n)
            if key in sizes:
                return sizes[key]
            if depth > 200:
                raise yaml.YAMLError("YAML nested more than 200 levels deep")
            total = 1
            if isinstance(n, yaml.SequenceNode):
                total += sum(expanded(c, depth + 1) for c in n.value)
            elif isinstance(n, yaml.MappingNode):
                total += sum(expanded(k, depth + 1) + expanded(v, depth + 1) for k, v in n.value)
            sizes[key] = total = min(total, max_nodes + 1)
            return total

        if expanded(node) > max_nodes:
            raise yaml.YAMLError(
                f"the document expands to more than {max_nodes} nodes (nested aliases?); "
                "expected a plain config"
            )
        return loader.construct_document(node)
    finally:
        loader.dispose()


def _short(exc: BaseException) -> str:
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= 200 else text[:199] + "…"


def save_config(path: str | os.PathLike[str], config: Any) -> Path:
    """Write a config atomically as JSON (``.json``) or YAML (any other suffix)."""
    from cinav.io.atomic import atomic_write_json, atomic_write_text

    p = Path(path)
    data = config_to_dict(config)
    if p.suffix.lower() == ".json":
        return atomic_write_json(p, data)
    import yaml

    return atomic_write_text(p, yaml.safe_dump(data, sort_keys=False, allow_unicode=True))
