"""Runners evaluate one parameter set on one dataset with one seed; the objective aggregates them.

A runner is any picklable object with run(params, dataset, seed, workdir) -> TrialResult, so trials
can go to local processes or Dask workers. `SlamRunner` calls the host tools as subprocesses
(`rangeslam run`, then `rangeslam eval`); `CommandRunner` runs any command template (another SLAM
system, with its configuration rendered from a template) and scores its map with the same
`rangeslam eval`; `SyntheticRunner` is a noisy test function of the unit-cube coordinates for dry runs
and tests without the core.
"""

from __future__ import annotations

import hashlib
import importlib
import json
import math
import os
import re
import shlex
import socket
import subprocess
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import yaml

from ..errors import InputError
from ..profiles import text as profile_text
from ..profiles.text import format_value
from .data import Dataset, DataSpec
from .space import SearchSpace


def worker_id() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


@dataclass
class TrialResult:
    """One run: the chosen metric (None when failed), all metrics the evaluator gave, and why a failed
    run failed. Paths are as written by the worker."""

    dataset: str
    seed: int
    value: float | None
    metrics: dict[str, float] = field(default_factory=dict)
    failed: bool = False
    reason: str = ""
    seconds: float = 0.0
    worker: str = ""
    map_yaml: str | None = None
    overlay: str | None = None


class Runner(Protocol):
    def run(self, params: dict[str, Any], dataset: Dataset, seed: int, workdir: Path) -> TrialResult: ...


def _tail(text: str, n: int = 3) -> str:
    lines = [ln for ln in (text or "").strip().splitlines() if ln.strip()]
    return " | ".join(lines[-n:]) if lines else "(no output)"


@dataclass
class SlamRunner:
    """Runs the core through `rangeslam run` and scores the map with `rangeslam eval`."""

    metric: str = "chamfer_mean_m"
    timeout_s: float = 900.0
    command: tuple[str, ...] = (sys.executable, "-m", "rangeslam.cli")

    def _call(self, args: list[str], timeout: float) -> tuple[int, str]:
        try:
            proc = subprocess.run([*self.command, *args], capture_output=True, text=True, timeout=timeout,
                                  check=False)
        except subprocess.TimeoutExpired:
            return -1, f"timed out after {timeout:g} s"
        except OSError as exc:
            return -2, str(exc)
        return proc.returncode, _tail(proc.stderr or proc.stdout)

    def run(self, params: dict[str, Any], dataset: Dataset, seed: int, workdir: Path) -> TrialResult:
        t0 = time.monotonic()
        workdir.mkdir(parents=True, exist_ok=True)
        res = TrialResult(dataset.name, seed, None, worker=worker_id())
        map_yaml, out_json, overlay = workdir / "map.yaml", workdir / "eval.json", workdir / "overlay.png"
        failure = self._make_map(params, dataset, seed, workdir)
        if failure:
            res.failed, res.reason = True, failure
        elif not map_yaml.is_file():
            res.failed, res.reason = True, f"{self._what} wrote no map ({map_yaml.name})"
        else:
            res.map_yaml = str(map_yaml)
            code, msg = self._call(["eval", "--map", str(map_yaml), "--gt", str(dataset.gt), "--json",
                                    str(out_json), "--overlay", str(overlay)], self.timeout_s)
            if code != 0:
                res.failed, res.reason = True, f"eval failed: {msg}"
            else:
                self._read_metrics(res, out_json)
        if overlay.is_file():
            res.overlay = str(overlay)
        res.seconds = time.monotonic() - t0
        return res

    _what = "slam run"

    def _make_map(self, params: dict[str, Any], dataset: Dataset, seed: int, workdir: Path) -> str:
        """Writes workdir/map.yaml (+ .pgm); returns why it failed, or ''."""
        profile = workdir / "profile.yaml"
        profile_text.write_profile(profile, profile_text.TextProfile(params=f32_inside_bounds(params),
                                                                     source=str(profile)))
        code, msg = self._call(["run", "--log", str(dataset.log), "--profile", str(profile),
                                "--map-out", str(workdir / "map.pgm"), "--traj-out", str(workdir / "traj.txt"),
                                "--seed", str(seed)], self.timeout_s)
        if code != 0:
            return f"slam run failed ({'exit ' + str(code) if code > 0 else msg}): {msg}"
        return ""

    def _read_metrics(self, res: TrialResult, out_json: Path) -> None:
        try:
            doc = json.loads(out_json.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            res.failed, res.reason = True, f"eval wrote no readable JSON: {exc}"
            return
        res.metrics = {k: float(v) for k, v in doc.items()
                       if isinstance(v, (int, float)) and not isinstance(v, bool)}
        v = res.metrics.get(self.metric)
        if v is None or not math.isfinite(v):
            res.failed, res.reason = True, f"eval gave no finite {self.metric} (diverged map?)"
        else:
            res.value = v


#: what a --runner command template may name; {python} is this interpreter (portable scripts)
PLACEHOLDERS = ("profile", "log", "gt", "map", "map_pgm", "map_base", "traj", "workdir", "seed", "dataset",
                "python")
_CMD_FIELD = re.compile(r"\{\{|\}\}|\{([^{}]*)\}")
_TEMPLATE_FIELD = re.compile(r"\{\{\s*([A-Za-z_][\w.\-]*)\s*\}\}")
_TEMPLATE_SUFFIXES = (".in", ".tmpl", ".template", ".j2")


def _fill_command(token: str, values: dict[str, str], where: str) -> str:
    """One argument of a command template: {name} -> its value, {{ and }} -> literal braces."""
    def sub(m: re.Match[str]) -> str:
        if m.group(0) in ("{{", "}}"):
            return m.group(0)[0]
        name = m.group(1)
        if name not in values:
            raise InputError(f"{where}: unknown placeholder {{{name}}} (known: "
                             + " ".join(f"{{{p}}}" for p in PLACEHOLDERS) + ")")
        return values[name]
    return _CMD_FIELD.sub(sub, token)


def f32_inside_bounds(params: dict[str, Any]) -> dict[str, Any]:
    """The parameters with every real value of an F32 key moved inside the key's bounds after
    rounding to float: the core validates the stored float against the double bounds, so e.g. a
    min_score of exactly 0.99 (0.99000001 as a float) would be refused."""
    from .schema import load_keys

    keys = load_keys()
    out = dict(params)
    for name, v in params.items():
        key = keys.get(name)
        if key is None or key.type != "real" or isinstance(v, bool) or not isinstance(v, (int, float)):
            continue
        f = np.float32(v)
        if float(f) > key.high:
            f = np.nextafter(np.float32(key.high), np.float32(-np.inf))
        elif float(f) < key.low:
            f = np.nextafter(np.float32(key.low), np.float32(np.inf))
        if float(f) != float(np.float32(v)):
            out[name] = float(f)
    return out


def template_fields(text: str) -> list[str]:
    """The {{name}} placeholders of a configuration template, in order of appearance, once each."""
    return list(dict.fromkeys(_TEMPLATE_FIELD.findall(text)))


def render_template(text: str, values: dict[str, Any], where: str = "template") -> str:
    """Replaces every {{name}} by values[name]; a name without a value is an InputError."""
    missing = [n for n in template_fields(text) if n not in values]
    if missing:
        raise InputError(f"{where}: no value for {', '.join('{{' + n + '}}' for n in missing)}")
    return _TEMPLATE_FIELD.sub(lambda m: format_value(values[m.group(1)]), text)


def rendered_name(template: Path) -> str:
    """carto.lua.in -> carto.lua; a name without a template suffix stays as it is."""
    name = template.name
    for suf in _TEMPLATE_SUFFIXES:
        if name.endswith(suf) and len(name) > len(suf):
            return name[: -len(suf)]
    return name


@dataclass
class CommandRunner(SlamRunner):
    """Runs an external command per trial, then scores its map with `rangeslam eval` like SlamRunner.

    The command template is split like a shell line (no shell runs it) and each argument gets its
    placeholders: {profile} the parameter file (profile.yaml with the flat parameters, or the rendered
    --render-template file), {log} and {gt} the dataset's files, {map} the map YAML to write
    (map_server format, beside {map_pgm}; {map_base} is the path without suffix, as map_saver -f
    takes it), {traj} a trajectory path, {workdir} the trial directory (also the working
    directory), {seed}, {dataset} and {python}. The command must exit 0 and write {map}."""

    template: str = ""
    render: str | None = None  # path of a configuration template with {{name}} placeholders
    template_text: str = ""
    argv: tuple[str, ...] = ()

    _what = "runner command"

    def __post_init__(self) -> None:
        try:
            self.argv = tuple(shlex.split(self.template))
        except ValueError as exc:
            raise InputError(f"--runner {self.template!r}: {exc}") from exc
        if not self.argv:
            raise InputError("--runner: empty command")
        dummy = {p: p for p in PLACEHOLDERS}
        for tok in self.argv:
            _fill_command(tok, dummy, f"--runner {self.template!r}")
        if self.render is not None:
            path = Path(self.render)
            try:
                self.template_text = path.read_text(encoding="utf-8")
            except (OSError, UnicodeDecodeError) as exc:
                raise InputError(f"--render-template {path}: cannot read: {exc}") from exc
            if not template_fields(self.template_text):
                raise InputError(f"--render-template {path}: no {{{{name}}}} placeholder in it")

    def check_fields(self, known: set[str]) -> None:
        """Every {{name}} of the template is a parameter (tuned, fixed or base) or a trial field."""
        unknown = [n for n in template_fields(self.template_text) if n not in known | {"seed", "dataset"}]
        if unknown:
            raise InputError(f"--render-template {self.render}: {', '.join('{{' + n + '}}' for n in unknown)} "
                             "is neither a parameter of the space, a fixed or base-profile key, nor "
                             "{{seed}}/{{dataset}}")

    def write_config(self, params: dict[str, Any], path: Path, seed: int = 0, dataset: str = "") -> Path:
        """Writes the parameter file a run gets (rendered template, or flat YAML) to path."""
        if self.render is None:
            path.write_text(yaml.safe_dump(dict(params), sort_keys=True), encoding="utf-8")
        else:
            values = {**params, "seed": seed, "dataset": dataset}
            path.write_text(render_template(self.template_text, values, str(self.render)), encoding="utf-8")
        return path

    def config_name(self) -> str:
        return rendered_name(Path(self.render)) if self.render is not None else "profile.yaml"

    def _make_map(self, params: dict[str, Any], dataset: Dataset, seed: int, workdir: Path) -> str:
        profile = self.write_config(params, workdir / self.config_name(), seed, dataset.name)
        values = {"profile": str(profile), "log": str(dataset.log), "gt": str(dataset.gt),
                  "map": str(workdir / "map.yaml"), "map_pgm": str(workdir / "map.pgm"),
                  "map_base": str(workdir / "map"), "traj": str(workdir / "traj.txt"),
                  "workdir": str(workdir), "seed": str(seed), "dataset": dataset.name,
                  "python": sys.executable}
        argv = [_fill_command(tok, values, "--runner") for tok in self.argv]
        log = workdir / "runner.log"
        try:
            with log.open("w", encoding="utf-8") as fh:
                proc = subprocess.run(argv, cwd=workdir, stdout=fh, stderr=subprocess.STDOUT, text=True,
                                      timeout=self.timeout_s, check=False)
        except subprocess.TimeoutExpired:
            return f"runner command timed out after {self.timeout_s:g} s"
        except OSError as exc:
            return f"runner command could not start: {exc}"
        if proc.returncode != 0:
            return f"runner command failed (exit {proc.returncode}): {_tail(log.read_text(encoding='utf-8'))}"
        return ""


@dataclass
class SyntheticRunner:
    """A smooth bowl in the unit cube with seed-dependent noise: error = floor + scale * sum_j
    w_j (u_j - c_j)^2 + noise. The centre c moves a little with the dataset name (so environments have
    different optima) and points with u_0 above fail_above fail like a diverged run."""

    space: SearchSpace
    noise: float = 0.01
    floor: float = 0.05
    scale: float = 1.0
    shift: float = 0.1
    fail_above: float = 2.0
    sleep_s: float = 0.0
    needs_files = False  # reads no log and no map

    def centre(self, dataset: str) -> np.ndarray:
        d = self.space.dim
        base = 0.3 + 0.4 * ((np.arange(d) * 0.6180339887) % 1.0)
        h = int(hashlib.sha256(dataset.encode()).hexdigest()[:8], 16)
        return np.clip(base + self.shift * (np.random.default_rng(h).random(d) - 0.5), 0.0, 1.0)

    def run(self, params: dict[str, Any], dataset: Dataset, seed: int, workdir: Path) -> TrialResult:
        t0 = time.monotonic()
        if self.sleep_s:
            time.sleep(self.sleep_s)
        u = self.space.to_unit({p: params[p] for p in self.space.names})
        res = TrialResult(dataset.name, seed, None, worker=worker_id())
        if u[0] > self.fail_above:
            res.failed, res.reason = True, "slam run failed: solver diverged (synthetic)"
        else:
            w = 1.0 + np.arange(self.space.dim) / max(1, self.space.dim - 1)
            key = [seed, *np.round(u * 1e9).astype(np.int64).tolist()]
            eps = self.noise * np.random.default_rng(np.abs(key)).standard_normal()
            v = self.floor + self.scale * float(np.sum(w * (u - self.centre(dataset.name)) ** 2)) + eps
            res.value = v
            res.metrics = {"chamfer_mean_m": v, "chamfer_median_m": 0.8 * v}
        res.seconds = time.monotonic() - t0
        return res


def is_command(spec: str) -> bool:
    return spec.startswith("cmd:") or "{" in spec


def make_runner(spec: str, space: SearchSpace, data: DataSpec, render: str | Path | None = None) -> Runner:
    """'slam' (default), 'synthetic[:key=value,...]', 'package.module:Class[:key=value,...]', or a
    command template ('cmd:...' or anything with a {placeholder}; see CommandRunner). render: a
    configuration template for the command runner."""
    if is_command(spec):
        runner = CommandRunner(metric=data.metric, timeout_s=data.timeout_s,
                               template=spec.removeprefix("cmd:"),
                               render=None if render is None else str(render))
        runner.check_fields(set(space.names) | set(space.fixed) | set(data.base_profile))
        return runner
    if render is not None:
        raise InputError("--render-template needs a command runner (--runner 'CMD {profile} ...')")
    name, _, opts = spec.partition(":")
    if ":" in opts and "=" not in opts.split(":")[0]:  # module:Class:opts
        cls_name, _, opts = opts.partition(":")
        name = f"{name}:{cls_name}"
    kwargs: dict[str, Any] = {}
    for item in filter(None, opts.split(",")):
        k, eq, v = item.partition("=")
        if not eq:
            raise InputError(f"--runner option {item!r}: expected key=value")
        kwargs[k.strip()] = yaml.safe_load(v)
    try:
        if name == "slam":
            return SlamRunner(metric=data.metric, timeout_s=data.timeout_s, **kwargs)
        if name == "synthetic":
            return SyntheticRunner(space=space, **kwargs)
        if ":" in name:
            mod, _, cls = name.partition(":")
            return getattr(importlib.import_module(mod), cls)(**kwargs)
    except TypeError as exc:
        raise InputError(f"--runner {spec}: {exc}") from exc
    except (ImportError, AttributeError) as exc:
        raise InputError(f"--runner {spec}: cannot load: {exc}") from exc
    raise InputError(f"--runner {spec}: unknown runner (slam, synthetic, module:Class, or a command "
                     "template with {placeholders})")


@dataclass
class Evaluation:
    """A trial's aggregate over its datasets and seeds."""

    value: float
    sem: float | None
    failed: bool
    reason: str
    per_dataset: dict[str, dict[str, Any]]
    runs: list[dict[str, Any]]
    worker: str
    seconds: float


def aggregate(results: list[TrialResult], data: DataSpec) -> Evaluation:
    """Per dataset: mean over seeds (failed runs count as the penalty) and its standard error; across
    datasets: weighted mean (SEMs combined) or weighted median (no SEM)."""
    per: dict[str, dict[str, Any]] = {}
    for ds in data.datasets:
        rs = [r for r in results if r.dataset == ds.name]
        vals = np.array([data.penalty_m if r.failed or r.value is None else r.value for r in rs], float)
        k = len(vals)
        sem = float(np.std(vals, ddof=1) / math.sqrt(k)) if k >= 2 else None
        metrics = {m: float(np.mean([r.metrics[m] for r in rs if m in r.metrics]))
                   for m in ("chamfer_mean_m", "chamfer_median_m") if any(m in r.metrics for r in rs)}
        per[ds.name] = {"mean": float(np.mean(vals)), "sem": sem, "n": k, "weight": ds.weight,
                        "failed": sum(r.failed for r in rs), "metrics": metrics}
    means = np.array([per[d.name]["mean"] for d in data.datasets])
    w = np.array([d.weight for d in data.datasets]) / sum(d.weight for d in data.datasets)
    sems = [per[d.name]["sem"] for d in data.datasets]
    if data.aggregate == "median":
        order = np.argsort(means)
        cum = np.cumsum(w[order])
        value = float(means[order][np.searchsorted(cum, 0.5)])
        sem = None
    else:
        value = float(w @ means)
        sem = float(math.sqrt(sum((wi * s) ** 2 for wi, s in zip(w, sems)))) if None not in sems else None
    failed = [r for r in results if r.failed]
    reason = "; ".join(sorted({f"{r.dataset}/seed {r.seed}: {r.reason}" for r in failed}))
    return Evaluation(value, sem, bool(failed), reason, per, [asdict(r) for r in results],
                      worker_id(), float(sum(r.seconds for r in results)))


def evaluate(runner: Runner, params: dict[str, Any], data: DataSpec, workdir: str) -> Evaluation:
    """Runs every (dataset, seed) of the data spec for one parameter set; a runner exception is a
    failed run with its message, never a lost trial. Executed inside the worker."""
    results: list[TrialResult] = []
    for ds in data.datasets:
        for seed in ds.seeds:
            wd = Path(workdir) / f"{ds.name}_s{seed}"
            try:
                results.append(runner.run(params, ds, seed, wd))
            except Exception as exc:  # noqa: BLE001 - any runner bug becomes a recorded failure
                results.append(TrialResult(ds.name, seed, None, failed=True, worker=worker_id(),
                                           reason=f"runner error: {type(exc).__name__}: {exc}"))
    return aggregate(results, data)
