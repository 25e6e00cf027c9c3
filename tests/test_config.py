from dataclasses import dataclass, field

import pytest

from padl.config import apply_overrides, config_from_dict, config_to_dict
from padl.errors import PadlError
from padl.sim import SimConfig


@dataclass
class Inner:
    rate: float = 0.1
    layers: list[int] = field(default_factory=lambda: [64, 64])


@dataclass
class Outer:
    name: str = "run"
    steps: int = 10
    inner: Inner = field(default_factory=Inner)
    flag: bool = False


def test_overrides_parse_types_and_nest():
    cfg = apply_overrides(Outer(), ["steps=20", "inner.rate=3e-4", "inner.layers=[8, 16]", "flag=true", "name=abc"])
    assert cfg == Outer(name="abc", steps=20, inner=Inner(rate=3e-4, layers=[8, 16]), flag=True)


def test_bad_overrides_are_clean_errors():
    with pytest.raises(PadlError, match="unknown key"):
        apply_overrides(Outer(), ["inner.nope=1"])
    with pytest.raises(PadlError, match="expected an integer"):
        apply_overrides(Outer(), ["steps=ten"])
    with pytest.raises(PadlError, match="key=value"):
        apply_overrides(Outer(), ["steps"])


def test_round_trip():
    cfg = Outer(inner=Inner(rate=0.5))
    assert config_from_dict(Outer, config_to_dict(cfg)) == cfg
    assert config_from_dict(SimConfig, {"num_envs": 8}).num_envs == 8
