"""Recipes: a training config as a YAML file a user can read, diff and rerun.

A recipe holds the keys of `TrainConfig` it sets (any subset, nested as in a run's
config.yaml); the rest keep the defaults. The shipped recipes live in `padl/recipes/`
(`skill`, `facing`, `location`, `strike`: the settings that made the shipped policies;
`paper`: the paper's network sizes and rules). A config resolves as: the defaults, then the
preset (`paper` = the paper recipe), then the recipe, then `--set key=value` overrides.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import yaml

from padl.config import apply_overrides, config_from_dict, config_to_dict, read_yaml
from padl.errors import PadlError
from padl.rl.config import TrainConfig

PRESETS = ("cpu", "paper")

# the shipped policy (padl/data/checkpoints/policies/NAME) that stands in for each shipped
# recipe's documented start (its `Init:` line: a stage of scripts/train_shipped.sh), for measuring
# a recipe without its stage chain (`padl bench train --recipe`, benchmarks/learning_per_sample.py)
RECIPE_STARTS: dict[str, str | None] = {"skill": "skill", "location": "skill", "strike": "location",
                                        "facing": "location", "paper": None}


def recipe_start(name: str) -> Path | None:
    """The shipped export a recipe starts from (RECIPE_STARTS), or None: from scratch (a recipe
    file, or a shipped policy that is missing)."""
    shipped = RECIPE_STARTS.get(name)
    if shipped is None:
        return None
    path = Path(str(resources.files("padl") / "data" / "checkpoints" / "policies" / shipped))
    return path if (path / "model.pt").is_file() else None


def recipes_dir() -> Path:
    return Path(str(resources.files("padl") / "recipes"))


def recipe_names() -> list[str]:
    return sorted(p.stem for p in recipes_dir().glob("*.yaml"))


def load_recipe(name_or_file: str) -> dict:
    """The settings of a shipped recipe (by name) or of a recipe file (a path ending in .yaml/.yml)."""
    path = Path(name_or_file)
    if path.suffix not in (".yaml", ".yml"):
        if name_or_file not in recipe_names():
            raise PadlError(f"unknown recipe {name_or_file!r} (shipped: {', '.join(recipe_names())}; or a .yaml file)")
        path = recipes_dir() / f"{name_or_file}.yaml"
    if not path.is_file():
        raise PadlError(f"{path}: no such recipe file")
    data = read_yaml(path, "recipe")
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise PadlError(f"{path}: a recipe is a mapping of config keys")
    return data


def merge(base: dict, update: dict) -> dict:
    """`update`'s keys over `base`'s, recursing into mappings that both hold."""
    out = dict(base)
    for key, value in update.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict) and key != "clip_weights":
            out[key] = merge(out[key], value)
        else:
            out[key] = value
    return out


def resolve_config(recipe: str | None = None, preset: str = "cpu", overrides: list[str] | None = None,
                   **top) -> TrainConfig:
    """Defaults -> preset -> recipe -> `top` (task, samples, num_envs, seed where not None) ->
    overrides."""
    if preset not in PRESETS:
        raise PadlError(f"unknown preset {preset!r} (known: {', '.join(PRESETS)})")
    data = config_to_dict(TrainConfig())
    if preset == "paper":
        data = merge(data, load_recipe("paper"))
    if recipe is not None:
        data = merge(data, load_recipe(recipe))
    data = merge(data, {k: v for k, v in top.items() if v is not None})
    cfg = config_from_dict(TrainConfig, data, f"recipe {recipe}" if recipe else "config")
    return apply_overrides(cfg, overrides or [])


def config_yaml(cfg: TrainConfig) -> str:
    """The config as `padl train --show-config` prints it (the `train:` part of a run's config.yaml)."""
    return yaml.safe_dump(config_to_dict(cfg), sort_keys=False)
