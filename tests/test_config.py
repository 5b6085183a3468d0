"""cinav.config: configs that round-trip through dicts, YAML and JSON."""

from __future__ import annotations

from dataclasses import dataclass, field

import pytest

from cinav.config import Config, load_config, save_config
from cinav.errors import ConfigError


@dataclass(frozen=True)
class Inner(Config):
    gain: float = 1.0
    levels: tuple[float, float] = (0.15, 0.30)

    def __post_init__(self) -> None:
        if not self.gain > 0:
            raise ConfigError(f"gain: expected a number > 0, got {self.gain!r}")


@dataclass(frozen=True)
class Outer(Config):
    name: str = "es"
    size: int = 100
    inner: Inner = field(default_factory=Inner)
    optional: Inner | None = None


def test_round_trip_dict_keeps_nested_configs_and_tuples():
    cfg = Outer(name="p2pl", size=7, inner=Inner(2.5, (0.1, 0.2)), optional=Inner(3.0))
    d = cfg.to_dict()
    assert d["inner"] == {"gain": 2.5, "levels": [0.1, 0.2]}
    back = Outer.from_dict(d)
    assert back == cfg
    assert isinstance(back.inner.levels, tuple)


@pytest.mark.parametrize("suffix", [".json", ".yaml"])
def test_round_trip_file(tmp_path, suffix):
    cfg = Outer(size=3, inner=Inner(0.5))
    path = save_config(tmp_path / f"c{suffix}", cfg)
    assert load_config(path, Outer) == cfg
    assert load_config(path, Outer, size=9).size == 9


def test_partial_mapping_takes_defaults_and_int_for_float():
    assert Outer.from_dict({"inner": {"gain": 2}}).inner.gain == 2.0


def test_unknown_key_is_named():
    with pytest.raises(ConfigError, match=r"config\.inner: unknown key\(s\) gian"):
        Outer.from_dict({"inner": {"gian": 2}})


def test_checks_of_the_class_apply_and_name_the_config():
    with pytest.raises(ConfigError, match=r"^config\.inner: gain: expected a number > 0"):
        Outer.from_dict({"inner": {"gain": -1}})


def test_bad_files_name_the_file(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_bytes(b"name: caf\xe9\n")
    with pytest.raises(ConfigError, match=r"bad\.yaml: expected UTF-8"):
        load_config(bad, Outer)
    bad.write_text("- 1\n- 2\n")
    with pytest.raises(ConfigError, match="expected a mapping"):
        load_config(bad, Outer)
    bad.write_text("size: !!int room\n")
    with pytest.raises(ConfigError, match=r"bad\.yaml: not valid YAML"):
        load_config(bad, Outer)
    with pytest.raises(ConfigError, match="cannot read"):
        load_config(tmp_path / "missing.yaml", Outer)
    with pytest.raises(ConfigError, match="is a folder"):
        load_config(tmp_path, Outer)


def test_yaml_alias_bomb_is_refused_quickly(tmp_path):
    bomb = tmp_path / "bomb.yaml"
    lines = ['a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    for k in range(1, 9):
        prev, cur = chr(ord("a") + k - 1), chr(ord("a") + k)
        lines.append(f"{cur}: &{cur} [" + ",".join([f"*{prev}"] * 9) + "]")
    bomb.write_text("\n".join(lines) + "\n")
    with pytest.raises(ConfigError, match="expands to more than 100000 nodes") as info:
        load_config(bomb, Outer)
    assert len(str(info.value)) < 300


def test_a_few_aliases_are_fine(tmp_path):
    p = tmp_path / "anchors.yaml"
    p.write_text("inner: &i {gain: 2.0}\noptional: *i\n")
    assert load_config(p, Outer).optional == Inner(2.0)
