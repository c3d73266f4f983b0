"""Profiles as text: the one reader of every layout the project has written, and the one writer.

Layouts read (all give the same parameters for the same content)::

    # what the writer writes (docs/profiles.md)      # tune-profile before this module
    format: rangeslam-profile/1                      sensor: sim_lidar
    sensor: sim_lidar                                constraint_builder.min_score: 0.7123
    sequence: 7            # optional                max_range: 7.25
    params:                                          tuning: {budget: 4, ...}
      max_range: 7.25
      constraint_builder.min_score: 0.7123           # hand-written (data/profiles/)
    tuning: {budget: 4, ...}   # metadata, kept      sensor: itof-80deg
                                                     parameters:
    # a board file's [profile] table (board.toml)      real_time_correlative_scan_matcher:
    [sensor]                                             linear_search_window: 0.1
    id = "sim_lidar"
    [profile]                                        # a bare mapping of parameters
    "max_range" = 12.0                               max_range: 6.0

Nested mappings flatten with dots; `algorithm` may be a front-end name. Every key outside the
metadata keys must be a schema key: an unknown one is an error naming the nearest valid key, so a
misspelt or misplaced parameter is never dropped. A bare name (`itof-80deg`) is a profile shipped
in rangeslam/data/profiles/.

A profile of an external system (tune-profile with a `schema: external` space) is written with
`schema: external` and its keys are not checked; the core's tools refuse it.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from ..errors import InputError
from . import format as pformat
from . import keys as schema_keys

FORMAT_TAG = pformat.FORMAT_TAG
SECTIONS = ("params", "parameters")
#: top-level keys that describe a profile instead of being parameters
METADATA_KEYS = frozenset({"format", "schema", "sensor", "sensor_id", "sequence", "name", "description",
                           "tuning", "meta", "metadata", "created", "space", "error", "format_version",
                           "signature"})
PROFILES_DIR = Path(__file__).resolve().parents[1] / "data" / "profiles"


@dataclass
class TextProfile:
    """A profile as read from text: flat parameters (u32 keys as int, f32 keys as given), the sensor
    as written (a name or a number, None when absent), and everything else that was not a parameter."""

    params: dict[str, Any] = field(default_factory=dict)
    sensor: str | int | None = None
    sequence: int | None = None
    metadata: dict[str, Any] = field(default_factory=dict)
    source: str = "<profile>"
    external: bool = False

    def sensor_id(self) -> int:
        if self.sensor is None:
            known = ", ".join(sorted(pformat.schema.SENSORS))
            raise InputError(f"{self.source}: no `sensor:` (one of {known}); the device needs it")
        try:
            return pformat.sensor_id(self.sensor)
        except InputError as exc:
            raise InputError(f"{self.source}: {exc}") from None

    def device_profile(self) -> pformat.Profile:
        """The binary-side Profile (validated as the device validates it)."""
        if self.external:
            raise InputError(f"{self.source}: a profile of an external system (schema: external) is not "
                             "a rangeslam profile")
        prof = pformat.Profile(sensor_id=self.sensor_id(), params=dict(self.params), seq=self.sequence)
        try:
            prof.config()
        except pformat.ProfileError as exc:
            raise pformat.ProfileError(exc.code, f"{self.source}: {exc}", exc.key) from None
        return prof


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


def check_param(name: str, value: Any, origin: str = "profile") -> float | int:
    """One parameter as the core takes it: a schema key (else an error naming the nearest one), a
    number inside the key's bounds (`algorithm` also by name). u32 keys come back as int, f32 keys
    unrounded (the core rounds them once, on the device and in `rangeslam run` alike)."""
    key = schema_keys.BY_NAME.get(name)
    if key is None:
        raise pformat.ProfileError("RS_ERR_NOT_FOUND", f"{origin}: unknown parameter {name!r} "
                                                       f"(nearest valid key: {schema_keys.nearest(name)})", name)
    if name == "algorithm" and isinstance(value, str):
        if value not in schema_keys.ALGORITHMS:
            raise pformat.ProfileError("RS_ERR_BAD_CONFIG", f"{origin}: algorithm must be one of "
                                       f"{', '.join(schema_keys.ALGORITHMS)}, not {value!r}", name)
        value = schema_keys.ALGORITHMS[value]
    try:
        pformat.check_value(name, value)
    except pformat.ProfileError as exc:
        raise pformat.ProfileError(exc.code, f"{origin}: {exc}", name) from None
    return int(value) if key.type == "u32" else float(value)


def normalise(params: Mapping[str, Any], origin: str = "profile") -> dict[str, float | int]:
    """Flattened and checked parameters (see check_param)."""
    return {k: check_param(k, v, origin) for k, v in flatten(params).items()}


def from_mapping(doc: Any, origin: str = "profile", *, external_ok: bool = False,
                 check_keys: bool = True) -> TextProfile:
    """A TextProfile from any layout (see the module doc). external_ok keeps the keys of a
    `schema: external` profile unchecked instead of refusing it; check_keys=False leaves every key
    and value as written (for a caller that checks them against its own schema)."""
    if doc is None:
        doc = {}
    if not isinstance(doc, Mapping):
        raise InputError(f"{origin}: a profile is a mapping of parameter names to values")
    fmt = doc.get("format", FORMAT_TAG)
    if fmt != FORMAT_TAG:
        raise InputError(f"{origin}: format {fmt!r} is not {FORMAT_TAG!r}")
    external = doc.get("schema", "core") == "external"
    if doc.get("schema", "core") not in ("core", "external"):
        raise InputError(f"{origin}: schema must be 'core' or 'external', not {doc['schema']!r}")
    if external and not external_ok:
        raise InputError(f"{origin}: a profile of an external system (schema: external), not of the core")
    raw: dict[str, Any] = {}
    for section in SECTIONS:
        if section in doc:
            body = doc[section] if doc[section] is not None else {}
            if not isinstance(body, Mapping):
                raise InputError(f"{origin}: '{section}' must be a mapping of parameter names to numbers")
            raw.update(flatten(body))
    top = flatten({k: v for k, v in doc.items() if k not in METADATA_KEYS and k not in SECTIONS})
    twice = sorted(set(top) & set(raw))
    if twice:
        raise InputError(f"{origin}: {', '.join(twice)} given both at top level and in the parameters section")
    raw.update(top)
    params = dict(raw) if external or not check_keys else {k: check_param(k, v, origin) for k, v in raw.items()}
    seq = doc.get("sequence")
    if seq is not None and (isinstance(seq, bool) or not isinstance(seq, int)):
        raise InputError(f"{origin}: 'sequence' must be an integer")
    sensor = doc.get("sensor", doc.get("sensor_id"))
    if sensor is not None and (isinstance(sensor, bool) or not isinstance(sensor, (str, int))):
        raise InputError(f"{origin}: 'sensor' must be a name or a number")
    meta = {k: v for k, v in doc.items()
            if k in METADATA_KEYS and k not in ("format", "schema", "sensor", "sensor_id", "sequence")}
    return TextProfile(params=params, sensor=sensor, sequence=seq, metadata=meta, source=origin,
                       external=external)


def _from_board(data: Mapping[str, Any], origin: str, check_keys: bool = True) -> TextProfile:
    sensor = data.get("sensor", {}).get("id") if isinstance(data.get("sensor"), Mapping) else None
    prof = from_mapping({"sensor": sensor, "params": data.get("profile", {})}, origin, check_keys=check_keys)
    prof.metadata = {"name": data.get("board", {}).get("name", Path(origin).parent.name)}
    return prof


def shipped() -> dict[str, Path]:
    """The profiles shipped with the package, by name."""
    return {p.stem: p for p in sorted(PROFILES_DIR.glob("*.yaml"))}


def yaml_problem(p: Path, exc: yaml.YAMLError) -> str:
    """One line for a YAML error: where and what."""
    mark = getattr(exc, "problem_mark", None)
    where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark is not None else ""
    what = getattr(exc, "problem", None) or str(exc).splitlines()[0]
    return f"{p}: not valid YAML{where}: {what}"


def read_text_input(p: Path, what: str) -> str:
    """A user's text file, or an InputError that names the problem (a directory, binary data)."""
    if p.is_dir():
        raise InputError(f"{what} {p} is a directory, not a file")
    try:
        return p.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise InputError(f"{what} {p} is not text (binary data: the wrong file?)") from None
    except OSError as exc:
        raise InputError(f"{what} {p}: cannot read: {exc.strerror}") from None


def resolve(path: str | Path) -> Path:
    """A path, or a bare name of a shipped profile."""
    p = Path(path)
    if not p.exists() and not p.suffix and p.name in shipped():
        return shipped()[p.name]
    if p.is_dir():
        raise InputError(f"profile {path} is a directory, not a file")
    if not p.is_file():
        raise InputError(f"profile {path} not found (shipped profiles: {', '.join(shipped())})")
    return p


def read_profile(path: str | Path, *, external_ok: bool = False, check_keys: bool = True) -> TextProfile:
    """Reads a profile file (YAML in any layout, or a board.toml's [profile]), or a shipped one by
    name; external_ok and check_keys as for from_mapping."""
    p = resolve(path)
    text = read_text_input(p, "profile")
    if p.suffix == ".toml":
        import tomllib  # Python 3.11+; only board files need it

        try:
            return _from_board(tomllib.loads(text), str(p), check_keys)
        except tomllib.TOMLDecodeError as exc:
            raise InputError(f"{p}: not valid TOML: {exc}") from None
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise InputError(yaml_problem(p, exc)) from None
    return from_mapping(doc, str(p), external_ok=external_ok, check_keys=check_keys)


def load_parameters(path: str | Path) -> dict[str, float | int]:
    """Only the parameters of a profile file (or shipped name)."""
    return read_profile(path).params


def describe(path: Path, width: int = 80) -> str:
    """The first sentence of a file's leading comment, cut to about width characters, for listings."""
    words: list[str] = []
    for line in path.read_text(encoding="utf-8").splitlines():
        if not line.startswith("#"):
            break
        words += line.lstrip("#").split()
    sentence = re.split(r"(?<=\.)\s", " ".join(words), maxsplit=1)[0]
    if len(sentence) > width:
        sentence = sentence[: sentence.rfind(" ", 0, width)].rstrip(",;:") + " ..."
    return sentence


def f32_text(value: float) -> float:
    """The shortest decimal that rounds to the same float32: what a value read from a device is."""
    held = pformat.f32(value)
    for digits in range(6, 10):
        short = float(f"{held:.{digits}g}")
        if pformat.f32(short) == held:
            return short
    return held


def _plain(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if hasattr(value, "item") and not isinstance(value, (str, bytes)):  # numpy scalars
        return value.item()
    return value


def dump(profile: TextProfile, header: str | None = None) -> str:
    """The text of a profile: format tag, sensor, sequence, params (schema order), then metadata."""
    doc: dict[str, Any] = {}
    if profile.external:
        doc["schema"] = "external"
        params = {k: _plain(profile.params[k]) for k in sorted(profile.params)}
    else:
        doc["format"] = FORMAT_TAG
        order = {k.name: k.id for k in pformat.schema.KEYS}
        params = {k: _plain(check_param(k, profile.params[k], profile.source))
                  for k in sorted(profile.params, key=lambda n: order.get(n, 1 << 30))}
    if profile.sensor is not None:
        doc["sensor"] = profile.sensor
    if profile.sequence is not None:
        doc["sequence"] = profile.sequence
    doc["params"] = params
    doc.update({k: _plain(v) for k, v in profile.metadata.items()})
    head = "".join(f"# {line}\n" if line else "#\n" for line in header.splitlines()) if header else ""
    return head + yaml.safe_dump(doc, sort_keys=False)


def write_profile(path: str | Path, profile: TextProfile, header: str | None = None) -> Path:
    """Writes dump(profile) to path (parents created); returns the path."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(dump(profile, header), encoding="utf-8")
    return p


def from_device(prof: pformat.Profile) -> TextProfile:
    """A decoded device profile as text: f32 values at their shortest exact decimals."""
    params = {k: (f32_text(v) if isinstance(v, float) else v) for k, v in prof.params.items()}
    return TextProfile(params=params, sensor=pformat.sensor_name(prof.sensor_id), sequence=prof.seq,
                       source="device")


def format_value(value: Any) -> str:
    """A parameter as configuration text (rs_run --set, Lua/YAML templates): booleans as true/false,
    integers as integers, reals with the shortest digits that read back to the same double."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise InputError(f"cannot render the non-finite value {value!r}")
        return repr(float(value))
    return str(value)
