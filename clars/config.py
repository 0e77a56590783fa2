"""The run configuration: ``workflow/config.yaml``, optionally a config file layered over it (the
keys it names replace the defaults), then ``--set`` overrides; checked against the schema."""

from __future__ import annotations

import math
from pathlib import Path

import jsonschema
import yaml

from clars.errors import ClarsError

REPO_ROOT = Path(__file__).resolve().parents[1]
# A wheel ships the config and its schema inside the package (pyproject.toml puts them at
# clars/workflow); a clone or an editable install reads the repository's workflow/.
_PACKAGED = Path(__file__).resolve().parent / "workflow"
WORKFLOW_DIR = _PACKAGED if _PACKAGED.is_dir() else REPO_ROOT / "workflow"
DEFAULT_CONFIG = WORKFLOW_DIR / "config.yaml"
SCHEMA = WORKFLOW_DIR / "schemas" / "config.schema.yaml"

class ConfigError(ClarsError):
    """A config file or ``--set`` override that is malformed or fails the schema."""


def _schema() -> dict:
    return yaml.safe_load(SCHEMA.read_text())


def schema_range(name: str) -> tuple[float, float]:
    """(minimum, maximum) that the schema allows a key or a definition (``grid_size``, ``seed``): the
    one source of a range that a command-line option shares with the config."""
    schema = _schema()
    spec = schema["properties"].get(name) or schema["definitions"][name]
    return spec.get("minimum", -math.inf), spec.get("maximum", math.inf)


def validate(config: dict, source: str | Path) -> dict:
    """Raise ConfigError naming ``source``, the key and the schema's message if ``config`` is invalid."""
    try:
        jsonschema.validate(config, _schema())
    except jsonschema.ValidationError as err:
        where = ".".join(str(p) for p in err.absolute_path) or "(top level)"
        raise ConfigError(f"{source}: {where}: {err.message}") from None
    return config


def parse_overrides(pairs: list[str], config: dict, source: str = "--set") -> dict:
    """Turn ``key=value`` strings into a dict; values are YAML (``0.3``, ``true``, ``[0, 1]``)."""
    overrides = {}
    for pair in pairs:
        key, sep, text = pair.partition("=")
        if not sep:
            raise ConfigError(f"{source}: {pair!r} is not key=value")
        if key not in config:
            raise ConfigError(f"{source}: unknown key {key!r}; valid keys: {', '.join(sorted(config))}")
        try:
            overrides[key] = yaml.safe_load(text)
        except yaml.YAMLError:
            raise ConfigError(f"{source}: {key}: {text!r} is not a valid value") from None
    return overrides


def _read(path: Path) -> dict:
    try:
        config = yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such config file") from None
    except yaml.YAMLError as err:
        line = getattr(getattr(err, "problem_mark", None), "line", None)
        raise ConfigError(f"{path}:{'' if line is None else line + 1}: not valid YAML") from None
    if not isinstance(config, dict):
        raise ConfigError(f"{path}: expected a mapping of keys to values")
    return config


def load_config(path: str | Path | None = None, overrides: list[str] = ()) -> dict:
    """The defaults, the keys of the config file ``path`` over them, then ``overrides``; every
    problem is one ConfigError line naming the file."""
    config = validate(_read(DEFAULT_CONFIG), DEFAULT_CONFIG)
    source = DEFAULT_CONFIG
    if path is not None:
        source = Path(path)
        layer = _read(source)
        unknown = sorted(set(layer) - set(config))
        if unknown:
            raise ConfigError(f"{source}: unknown key {unknown[0]!r}; valid keys: {', '.join(sorted(config))}")
        config.update(layer)
        validate(config, source)
    config.update(parse_overrides(list(overrides), config))
    return validate(config, f"{source} with --set {' '.join(overrides)}" if overrides else source)
