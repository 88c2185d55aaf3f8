"""The config machinery: defaults, TOML, overrides, strict validation."""

from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import pytest

from dmptamp.config import apply_overrides, from_dict, load_config, to_dict
from dmptamp.errors import ConfigError, InputError


@dataclass(frozen=True)
class Inner:
    sigma: float = 0.04
    n_rollouts: int = 10

    def validate(self) -> None:
        if self.sigma <= 0:
            raise ConfigError(f"inner.sigma must be > 0, got {self.sigma}")


@dataclass(frozen=True)
class Outer:
    inner: Inner = field(default_factory=Inner)
    name: Literal["thesis", "ijspeert"] = "thesis"
    rls: tuple[float, ...] = (0.1, 0.2)


def test_defaults_round_trip_through_dict() -> None:
    cfg = Outer()
    assert from_dict(Outer, to_dict(cfg)) == cfg


def test_toml_file_overrides_defaults(tmp_path: Path) -> None:
    path = tmp_path / "c.toml"
    path.write_text('name = "ijspeert"\n[inner]\nsigma = 0.1\n')
    cfg = load_config(Outer, path)
    assert cfg.name == "ijspeert"
    assert cfg.inner.sigma == 0.1
    assert cfg.inner.n_rollouts == 10


def test_set_overrides_parse_toml_literals() -> None:
    cfg = apply_overrides(Outer(), ["inner.sigma=0.5", "inner.n_rollouts=4", "rls=[0.3]"])
    assert cfg.inner == Inner(sigma=0.5, n_rollouts=4)
    assert cfg.rls == (0.3,)


@pytest.mark.parametrize(
    ("override", "fragment"),
    [
        ("inner.sgma=1", "unknown key 'sgma'"),
        ("inner.sigma=-1", "must be > 0"),
        ("inner.n_rollouts=2.5", "expected an integer"),
        ("name=other", "is not one of"),
        ("nokey", "expected key=value"),
    ],
)
def test_bad_overrides_name_the_problem(override: str, fragment: str) -> None:
    with pytest.raises(ConfigError, match=fragment):
        apply_overrides(Outer(), [override])


def test_unknown_toml_key_lists_valid_keys(tmp_path: Path) -> None:
    path = tmp_path / "c.toml"
    path.write_text("[inner]\nsimga = 0.1\n")
    with pytest.raises(ConfigError, match="valid keys: sigma, n_rollouts"):
        load_config(Outer, path)


def test_missing_or_malformed_file_is_an_input_error(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="not found"):
        load_config(Outer, tmp_path / "absent.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("name = \n")
    with pytest.raises(InputError, match="not valid TOML"):
        load_config(Outer, bad)
