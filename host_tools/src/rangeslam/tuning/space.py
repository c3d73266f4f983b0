"""Search spaces: which schema keys are tuned, over which range, as int or real, on a log scale or not.

A space with `schema: external` tunes another system's parameters (through a command runner): its
names are not checked against the core's schema, and `default:` per parameter gives the baseline.

A bound may be the word `data` for the keys whose sensible range depends on the sensor's units
and reach (DATA_BOUNDS): it is taken from the tuning logs (:func:`resolve_data_bounds`), so that
`filter.min_amplitude` is searched in the logs' own amplitude units, whatever they are.

The optimiser works on the unit cube. Log-scaled parameters are transformed (natural log) before the
affine map to [0, 1]. An integer parameter v in [low, high] owns the cell [v - 0.5, v + 0.5] (in the
transformed scale), so every integer gets the same share of the cube and rounding is exact.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ..errors import InputError
from .schema import SchemaKey, load_keys

#: the spaces shipped with the package (name -> YAML path)
SPACES_DIR = Path(__file__).resolve().parents[1] / "data" / "spaces"


@dataclass(frozen=True)
class Param:
    name: str
    low: float
    high: float
    type: str = "real"  # "real" | "int"
    log: bool = False

    @property
    def is_int(self) -> bool:
        return self.type == "int"

    def _t(self, v: float) -> float:
        return math.log(v) if self.log else float(v)

    def _t_inv(self, t: float) -> float:
        return math.exp(t) if self.log else float(t)

    def _edges(self) -> tuple[float, float]:
        pad = 0.5 if self.is_int else 0.0
        return self._t(self.low - pad), self._t(self.high + pad)

    def to_unit(self, value: float) -> float:
        a, b = self._edges()
        return (self._t(value) - a) / (b - a)

    def from_unit(self, u: float) -> float | int:
        a, b = self._edges()
        v = self._t_inv(a + float(np.clip(u, 0.0, 1.0)) * (b - a))
        if self.is_int:
            return int(min(max(round(v), self.low), self.high))
        return float(min(max(v, self.low), self.high))


@dataclass
class SearchSpace:
    params: list[Param]
    name: str = "space"
    fixed: dict[str, float] = field(default_factory=dict)
    source: str = ""
    external: bool = False  # parameters of another system, not the core's schema keys
    defaults: dict[str, float] = field(default_factory=dict)  # `default:` of the YAML, by name
    from_data: dict[str, tuple[bool, bool]] = field(default_factory=dict)  # (low, high) to take from the logs

    @property
    def dim(self) -> int:
        return len(self.params)

    @property
    def names(self) -> list[str]:
        return [p.name for p in self.params]

    @property
    def int_mask(self) -> np.ndarray:
        return np.array([p.is_int for p in self.params], dtype=bool)

    def to_params(self, u: np.ndarray) -> dict[str, float | int]:
        """Unit-cube point -> parameter values (ints as Python ints)."""
        return {p.name: p.from_unit(float(x)) for p, x in zip(self.params, np.asarray(u, float))}

    def to_unit(self, params: dict[str, Any]) -> np.ndarray:
        return np.array([p.to_unit(float(params[p.name])) for p in self.params])

    def snap(self, u: np.ndarray) -> np.ndarray:
        """Moves the integer coordinates of u (n x d or d) onto their lattice; reals unchanged."""
        u = np.clip(np.array(u, dtype=float), 0.0, 1.0)
        flat = u.reshape(-1, self.dim)
        for j, p in enumerate(self.params):
            if p.is_int:
                flat[:, j] = [p.to_unit(p.from_unit(x)) for x in flat[:, j]]
        return u

    def rounded_neighbours(self, u: np.ndarray, max_enumerated: int = 6) -> np.ndarray:
        """The lattice points around a relaxed point: every floor/ceil combination of the integer
        coordinates when there are at most max_enumerated of them, else the nearest point and its
        single-coordinate flips. Rows are unique."""
        u = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
        choices: list[list[float]] = []
        for x, p in zip(u, self.params):
            if not p.is_int:
                choices.append([float(x)])
                continue
            a, b = p._edges()
            v = p._t_inv(a + x * (b - a))
            lo = int(min(max(math.floor(v), p.low), p.high))
            hi = int(min(max(math.ceil(v), p.low), p.high))
            choices.append(sorted({p.to_unit(lo), p.to_unit(hi)}))
        n_int = int(self.int_mask.sum())
        if n_int <= max_enumerated:
            pts = np.array(list(itertools.product(*choices)), dtype=float)
        else:
            base = self.snap(u)
            rows = [base]
            for j, c in enumerate(choices):
                for alt in c:
                    if self.params[j].is_int and alt != base[j]:
                        r = base.copy()
                        r[j] = alt
                        rows.append(r)
            pts = np.array(rows)
        return np.unique(pts, axis=0)

    def default_of(self, p: Param, schema: dict[str, SchemaKey] | None = None) -> float | int | None:
        """The untuned value of p: the YAML's `default:`, else the core's schema default (None for an
        external parameter without one)."""
        if p.name in self.defaults:
            v = self.defaults[p.name]
        elif self.external:
            return None
        else:
            v = (schema if schema is not None else load_keys())[p.name].default
        return int(v) if p.is_int else float(v)

    def digest(self) -> str:
        """Identity of the space for the trial database (a resume must use the same space)."""
        doc: dict[str, Any] = {"params": [p.__dict__ for p in self.params], "fixed": self.fixed}
        if self.external or self.defaults:  # absent for older spaces: their digests stay the same
            doc.update(external=self.external, defaults=self.defaults)
        blob = json.dumps(doc, sort_keys=True)
        return hashlib.sha256(blob.encode()).hexdigest()[:16]


#: keys whose bounds may be `data`, and how each bound is read from the logs' figures (loginfo):
#: (low rule, high rule), each a function of the list of per-log infos.
DATA_BOUNDS: dict[str, tuple[Any, Any]] = {
    # up to the amplitude below which a quarter of some log's returns lie: never the whole scan
    "filter.min_amplitude": (lambda infos: 0.0, lambda infos: min(i["amplitude"]["p25"] for i in infos)),
    # from the median return to the farthest real one
    "max_range": (lambda infos: max(i["range_m"]["p50"] for i in infos),
                  lambda infos: min(i["range_m"]["max"] for i in infos)),
    "min_range": (lambda infos: 0.0, lambda infos: min(i["range_m"]["p01"] for i in infos)),
}


def resolve_data_bounds(space: SearchSpace, logs: list[Path], info_of: Any = None) -> SearchSpace:
    """The space with every `data` bound read from the logs (rs_log_info); InputError when a log
    cannot supply it (e.g. no amplitudes for filter.min_amplitude). info_of: log -> info (tests)."""
    if not space.from_data:
        return space
    if info_of is None:
        from ..loginfo import log_info as info_of
    infos = [info_of(log) for log in logs]
    params = []
    for p in space.params:
        flags = space.from_data.get(p.name)
        if flags is None:
            params.append(p)
            continue
        if p.name == "filter.min_amplitude":
            bare = [str(log) for log, i in zip(logs, infos) if not i["amplitude"].get("n")]
            if bare:
                raise InputError(f"{space.source}: {p.name} takes its range from the data, but "
                                 f"{', '.join(bare)} holds no amplitudes")
        elif not all(i["range_m"].get("n") for i in infos):
            raise InputError(f"{space.source}: {p.name} takes its range from the data, but a log has no return")
        lo_rule, hi_rule = DATA_BOUNDS[p.name]
        low = float(lo_rule(infos)) if flags[0] else p.low
        high = float(hi_rule(infos)) if flags[1] else p.high
        q = Param(p.name, low, high, p.type, p.log)
        validate_param(q, None, f"{space.source}: {p.name} (range from the data: [{low:.6g}, {high:.6g}])")
        params.append(q)
    return SearchSpace(params=params, name=space.name, fixed=dict(space.fixed), source=space.source,
                       external=space.external, defaults=dict(space.defaults))


def _as_bool(value: Any, where: str) -> bool:
    if isinstance(value, bool):
        return value
    raise InputError(f"{where}: 'log' must be true or false, got {value!r}")


def _as_number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise InputError(f"{where} must be a finite number, got {value!r}")
    return float(value)


def validate_param(p: Param, schema: dict[str, SchemaKey] | None, where: str) -> None:
    """Range and type checks; against the core's schema unless schema is None (external space)."""
    key = schema.get(p.name) if schema is not None else None
    if key is None and schema is not None:
        close = [n for n in schema if n.split(".")[-1] == p.name.split(".")[-1]]
        hint = f" (did you mean {', '.join(close)}?)" if close else ""
        raise InputError(f"{where}: unknown parameter {p.name!r}: not a key of the core's schema{hint}")
    if p.type not in ("int", "real"):
        raise InputError(f"{where}: type must be 'int' or 'real', got {p.type!r}")
    if key is not None and key.type == "int" and p.type != "int":
        raise InputError(f"{where}: {p.name} is an integer in the core's schema: use type: int")
    if p.low == p.high:
        raise InputError(f"{where}: empty range [{p.low:g}, {p.high:g}]")
    if p.low > p.high:
        raise InputError(f"{where}: inverted range: low {p.low:g} > high {p.high:g}")
    if p.log and p.low <= 0:
        raise InputError(f"{where}: log scale needs low > 0, got {p.low:g}")
    if p.is_int and (p.low != math.floor(p.low) or p.high != math.floor(p.high)):
        raise InputError(f"{where}: integer parameter needs integer bounds, got [{p.low:g}, {p.high:g}]")
    if key is not None and (p.low < key.low or p.high > key.high):
        raise InputError(f"{where}: range [{p.low:g}, {p.high:g}] leaves the schema's bounds "
                         f"[{key.low:g}, {key.high:g}] of {p.name}")


def space_from_mapping(doc: Any, source: str = "<space>",
                       schema: dict[str, SchemaKey] | None = None) -> SearchSpace:
    """Builds and validates a space from its YAML mapping; every problem is an InputError."""
    schema = schema if schema is not None else load_keys()
    if not isinstance(doc, dict) or not isinstance(doc.get("parameters"), list) or not doc["parameters"]:
        raise InputError(f"{source}: expected a mapping with a non-empty 'parameters' list")
    kind = doc.get("schema", "core")
    if kind not in ("core", "external"):
        raise InputError(f"{source}: schema must be 'core' (the core's keys) or 'external', got {kind!r}")
    external = kind == "external"
    params: list[Param] = []
    defaults: dict[str, float] = {}
    from_data: dict[str, tuple[bool, bool]] = {}
    for i, entry in enumerate(doc["parameters"]):
        where = f"{source}: parameters[{i}]"
        if not isinstance(entry, dict) or "name" not in entry:
            raise InputError(f"{where}: expected a mapping with name, low, high")
        where = f"{source}: {entry['name']}"
        unknown = set(entry) - {"name", "low", "high", "type", "log", "default"}
        if unknown:
            raise InputError(f"{where}: unknown field(s) {', '.join(sorted(unknown))}")
        for req in ("low", "high"):
            if req not in entry:
                raise InputError(f"{where}: missing '{req}'")
        flags = (entry["low"] == "data", entry["high"] == "data")
        if any(flags) and (external or entry["name"] not in DATA_BOUNDS):
            raise InputError(f"{where}: only {', '.join(DATA_BOUNDS)} may take a bound from the data")
        key = schema.get(str(entry["name"]))
        # a data bound stands at the schema's bound until the logs are read (resolve_data_bounds)
        low = key.low if flags[0] and key else _as_number(entry["low"], f"{where}: low")
        high = key.high if flags[1] and key else _as_number(entry["high"], f"{where}: high")
        p = Param(name=str(entry["name"]), low=low, high=high, type=str(entry.get("type", "real")),
                  log=_as_bool(entry.get("log", False), where))
        validate_param(p, None if external else schema, where)
        if any(flags):
            from_data[p.name] = flags
        if p.name in {q.name for q in params}:
            raise InputError(f"{where}: listed twice")
        if "default" in entry:
            d = _as_number(entry["default"], f"{where}: default")
            if not p.low <= d <= p.high or (p.is_int and d != math.floor(d)):
                raise InputError(f"{where}: default {entry['default']!r} is not a value of the range "
                                 f"[{p.low:g}, {p.high:g}]" + (" (an integer)" if p.is_int else ""))
            defaults[p.name] = int(d) if p.is_int else d
        params.append(p)
    fixed_doc = doc.get("fixed") or {}
    if not isinstance(fixed_doc, dict):
        raise InputError(f"{source}: 'fixed' must be a mapping of schema keys to values")
    fixed: dict[str, float] = {}
    for name, value in fixed_doc.items():
        if external:
            if name in {p.name for p in params}:
                raise InputError(f"{source}: {name} is both tuned and fixed")
            if isinstance(value, bool) or not isinstance(value, (int, float, str)):
                raise InputError(f"{source}: fixed: {name} must be a number or a string, got {value!r}")
            fixed[str(name)] = value
            continue
        key = schema.get(name)
        if key is None:
            raise InputError(f"{source}: fixed: unknown parameter {name!r}")
        v = _as_number(value, f"{source}: fixed: {name}")
        if not key.low <= v <= key.high or (key.type == "int" and v != math.floor(v)):
            raise InputError(f"{source}: fixed: {name} = {value!r} leaves the schema's bounds "
                             f"[{key.low:g}, {key.high:g}]" + (" or is not an integer" if key.type == "int" else ""))
        if name in {p.name for p in params}:
            raise InputError(f"{source}: {name} is both tuned and fixed")
        fixed[name] = int(v) if key.type == "int" else v
    extra = set(doc) - {"name", "parameters", "fixed", "schema"}
    if extra:
        raise InputError(f"{source}: unknown field(s) {', '.join(sorted(extra))}")
    return SearchSpace(params=params, name=str(doc.get("name", Path(source).stem)), fixed=fixed,
                       source=source, external=external, defaults=defaults, from_data=from_data)


def load_space(path: str | Path) -> SearchSpace:
    """Loads a space YAML; a bare name (e.g. 'paper5') means a space shipped with the package."""
    p = Path(path)
    if not p.exists() and not p.suffix and (SPACES_DIR / f"{p.name}.yaml").exists():
        p = SPACES_DIR / f"{p.name}.yaml"
    if not p.exists():
        shipped = ", ".join(sorted(q.stem for q in SPACES_DIR.glob("*.yaml")))
        raise InputError(f"search space {path} not found (shipped spaces: {shipped})")
    from ..profiles.text import read_text_input, yaml_problem

    try:
        doc = yaml.safe_load(read_text_input(p, "search space"))
    except yaml.YAMLError as exc:
        raise InputError(yaml_problem(p, exc)) from None
    return space_from_mapping(doc, str(p))
