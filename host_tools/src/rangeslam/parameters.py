"""Parameter profiles as people write them (YAML) turned into the core's flat schema keys.

A profile is either a bare mapping of parameters or a mapping with a `parameters:` section next to
metadata (sensor, name, ...). Nested mappings are flattened with dots, so
`constraint_builder: {min_score: 0.6}` and `constraint_builder.min_score: 0.6` are the same.
`algorithm` may be given by name (graph, hector, rbpf).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

import yaml

from .errors import InputError

ALGORITHMS = {"graph": 0, "hector": 1, "rbpf": 2}
METADATA_KEYS = {"sensor", "sensor_id", "name", "meta", "metadata", "format_version", "sequence",
                 "description", "created", "space", "error", "tuning"}


def flatten(mapping: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested mappings to dotted keys."""
    flat: dict[str, Any] = {}
    for key, value in mapping.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            flat.update(flatten(value, name + "."))
        else:
            flat[name] = value
    return flat


def normalise(params: Mapping[str, Any]) -> dict[str, float]:
    """Flat keys with numeric values; `algorithm` names become their numbers."""
    out: dict[str, float] = {}
    for key, value in flatten(params).items():
        if key == "algorithm" and isinstance(value, str):
            if value not in ALGORITHMS:
                raise InputError(f"algorithm must be one of {', '.join(ALGORITHMS)}, not {value!r}")
            value = ALGORITHMS[value]
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise InputError(f"parameter {key} must be a number, not {value!r}")
        out[key] = float(value)
    return out


def load_parameters(path: str | Path) -> dict[str, float]:
    """Reads a profile YAML; raises InputError with the reason when it is unusable."""
    p = Path(path)
    if not p.is_file():
        raise InputError(f"profile {p} does not exist")
    try:
        doc = yaml.safe_load(p.read_text())
    except yaml.YAMLError as exc:
        raise InputError(f"profile {p} is not valid YAML: {exc}") from exc
    if doc is None:
        return {}
    if not isinstance(doc, Mapping):
        raise InputError(f"profile {p} must be a mapping of parameter names to values")
    if "parameters" in doc:
        section = doc["parameters"] or {}
        if not isinstance(section, Mapping):
            raise InputError(f"profile {p}: `parameters` must be a mapping")
        return normalise(section)
    return normalise({k: v for k, v in doc.items() if k not in METADATA_KEYS})


def format_value(value: float) -> str:
    """A value as the native tools read it (integers without a fraction)."""
    return str(int(value)) if float(value).is_integer() else repr(float(value))
