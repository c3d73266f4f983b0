"""The study report: Markdown and HTML with PNG plots (best error per iteration, rolling median of
all errors, the best map's overlay) and the paper's two tables (parameters; error per dataset)."""

from __future__ import annotations

import html
import math
import shutil
from pathlib import Path
from typing import Any

import numpy as np

from .data import DataSpec
from .schema import load_keys
from .space import SearchSpace
from .store import TrialRow
from .study import StudyResult

Block = tuple[Any, ...]
WINDOW = 10


def rolling_median(values: np.ndarray, window: int = WINDOW) -> np.ndarray:
    return np.array([np.median(values[max(0, i - window + 1): i + 1]) for i in range(len(values))])


def running_best(rows: list[TrialRow]) -> np.ndarray:
    best, out = math.inf, []
    for r in rows:
        if r.status == "complete" and r.value is not None:
            best = min(best, r.value)
        out.append(best)
    return np.array(out)


def _fmt(v: Any, digits: int = 4) -> str:
    if v is None:
        return "–"
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "–" if not math.isfinite(v) else f"{v:.{digits}g}"
    return str(v)


def _plots(res: StudyResult, out: Path, n_init: int, metric: str) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = res.trials
    it = np.arange(1, len(rows) + 1)
    vals = np.array([r.value if r.value is not None else np.nan for r in rows], float)
    failed = np.array([r.status == "failed" for r in rows])
    names = []
    fig, ax = plt.subplots(figsize=(6.4, 3.6), dpi=110)
    ax.step(it, running_best(rows), where="post", color="tab:blue", label="best so far")
    ax.axvline(n_init + 0.5, color="grey", ls=":", label="end of Sobol design")
    ax.set_xlabel("iteration")
    ax.set_ylabel(f"best {metric}")
    ax.set_yscale("log" if np.nanmin(vals[~failed], initial=np.inf) > 0 else "linear")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "best_error.png")
    plt.close(fig)
    names.append("best_error.png")
    fig, ax = plt.subplots(figsize=(6.4, 3.6), dpi=110)
    ax.scatter(it[~failed], vals[~failed], s=10, color="tab:grey", alpha=0.6, label="trial")
    if failed.any():
        ax.scatter(it[failed], vals[failed], s=18, marker="x", color="tab:red", label="failed (penalty)")
    ax.plot(it, rolling_median(vals), color="tab:orange", label=f"rolling median (window {WINDOW})")
    ax.axvline(n_init + 0.5, color="grey", ls=":")
    ax.set_xlabel("iteration")
    ax.set_ylabel(metric)
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "rolling_median.png")
    plt.close(fig)
    names.append("rolling_median.png")
    return names


def _dataset_rows(data: DataSpec, best: TrialRow, base: TrialRow | None) -> list[list[str]]:
    out = []
    for ds in data.datasets:
        t = best.detail.get("per_dataset", {}).get(ds.name, {})
        b = base.detail.get("per_dataset", {}).get(ds.name, {}) if base else {}
        tm, bm = t.get("metrics", {}), b.get("metrics", {})
        change = "–"
        if b.get("mean") and t.get("mean") is not None:
            change = f"{100.0 * (t['mean'] - b['mean']) / b['mean']:+.1f} %"
        out.append([ds.name, _fmt(bm.get("chamfer_mean_m")), _fmt(bm.get("chamfer_median_m")),
                    _fmt(tm.get("chamfer_mean_m")), _fmt(tm.get("chamfer_median_m")),
                    f"{_fmt(t.get('mean'))} ± {_fmt(t.get('sem'), 2)}", change])
    return out


def build_blocks(res: StudyResult, space: SearchSpace, data: DataSpec, n_init: int, plots: list[str],
                 overlay: str | None) -> list[Block]:
    schema = None if space.external else load_keys()
    rows = res.trials
    n_failed = sum(r.status == "failed" for r in rows)
    best = res.best
    blocks: list[Block] = [
        ("h1", f"Tuning report: {space.name} on {', '.join(d.name for d in data.datasets)}"),
        ("p", (f"Sensor {data.sensor}; objective {data.aggregate} of {data.metric} over "
               f"{len(data.datasets)} dataset(s); {len(rows)} trials ({min(n_init, len(rows))} Sobol, "
               f"{max(0, len(rows) - n_init)} GP log-EI), {n_failed} failed.")),
        ("p", (f"Recommended (lowest posterior mean among observed points): trial {best.id}, predicted "
               f"{_fmt(res.predicted_mean)} ± {_fmt(res.predicted_sd, 2)}, observed {_fmt(best.value)}"
               + (f" ± {_fmt(best.sem, 2)}" if best.sem is not None else "") + ".")),
        ("h2", "Convergence"),
        *[("img", p, p.rsplit(".", 1)[0].replace("_", " ")) for p in plots],
        ("h2", "Table I: parameters"),
        ("table", ["parameter", "range", "scale", "type", "default", "tuned"],
         [[p.name, f"{_fmt(p.low)} – {_fmt(p.high)}", "log" if p.log else "linear", p.type,
           _fmt(space.default_of(p, schema)), _fmt(best.params[p.name])]
          for p in space.params]),
        ("h2", "Table II: error per dataset (m)"),
        ("table", ["dataset", "default mean", "default median", "tuned mean", "tuned median",
                   "objective ± SEM", "change"], _dataset_rows(data, best, res.baseline)),
        ("h2", "Best map on the ground truth"),
        ("img", overlay, "overlay of the best map (SLAM blue, ground truth red)") if overlay
        else ("p", "The evaluator wrote no overlay for the best trial."),
    ]
    fails = [[str(r.id), r.reason or ""] for r in rows if r.status == "failed"]
    if fails:
        blocks += [("h2", "Failed trials (recorded with the penalty)"), ("table", ["trial", "reason"], fails)]
    top = sorted((r for r in rows if r.status == "complete"), key=lambda r: r.value)[:10]
    blocks += [("h2", "Ten best trials"),
               ("table", ["trial", "generator", "error", *space.names],
                [[str(r.id), r.generator, _fmt(r.value), *[_fmt(r.params[n]) for n in space.names]] for r in top])]
    return blocks


def render_markdown(blocks: list[Block]) -> str:
    out = []
    for b in blocks:
        if b[0] == "h1":
            out.append(f"# {b[1]}\n")
        elif b[0] == "h2":
            out.append(f"## {b[1]}\n")
        elif b[0] == "p":
            out.append(f"{b[1]}\n")
        elif b[0] == "img":
            out.append(f"![{b[2]}]({b[1]})\n")
        elif b[0] == "table":
            out.append("| " + " | ".join(b[1]) + " |")
            out.append("|" + "---|" * len(b[1]))
            out.extend("| " + " | ".join(c.replace("|", "\\|") for c in row) + " |" for row in b[2])
            out.append("")
    return "\n".join(out)


def _anchor(title: str) -> str:
    return "-".join("".join(c if c.isalnum() else " " for c in title.lower()).split())


def render_html(blocks: list[Block], title: str) -> str:
    """A self-contained page: every section in the contents, every plot linked to its full-size PNG,
    the Markdown version linked at the end (all relative, so the directory can be moved)."""
    e = html.escape
    head = (f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>{e(title)}</title><style>"
            "body{font-family:sans-serif;max-width:60em;margin:2em auto}table{border-collapse:collapse}"
            "td,th{border:1px solid #999;padding:2px 6px;text-align:right}td:first-child{text-align:left}"
            "img{max-width:100%}nav li{display:inline;margin-right:1em}"
            "</style></head><body>")
    out = [head]
    sections = [b[1] for b in blocks if b[0] == "h2"]
    for b in blocks:
        if b[0] == "h2":
            out.append(f"<h2 id='{e(_anchor(b[1]))}'>{e(b[1])}</h2>")
        elif b[0] in ("h1", "p"):
            out.append(f"<{b[0]}>{e(b[1])}</{b[0]}>")
            if b[0] == "h1":
                out.append("<nav><ul>" + "".join(f"<li><a href='#{e(_anchor(t))}'>{e(t)}</a></li>"
                                                 for t in sections) + "</ul></nav>")
        elif b[0] == "img":
            out.append(f"<p><a href='{e(b[1])}'><img src='{e(b[1])}' alt='{e(b[2])}'></a></p>")
        elif b[0] == "table":
            out.append("<table><tr>" + "".join(f"<th>{e(h)}</th>" for h in b[1]) + "</tr>")
            out.extend("<tr>" + "".join(f"<td>{e(c)}</td>" for c in row) + "</tr>" for row in b[2])
            out.append("</table>")
    out.append("<hr><p><a href='report.md'>This report as Markdown</a></p></body></html>")
    return "\n".join(out)


def write_report(res: StudyResult, space: SearchSpace, data: DataSpec, n_init: int, out: Path) -> Path:
    """Writes out/report.md, out/report.html and the PNGs; returns the Markdown path."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    plots = _plots(res, out, n_init, data.metric)
    overlay = None
    for run in res.best.detail.get("runs", []):
        src = run.get("overlay")
        if src and Path(src).is_file():
            overlay = "overlay_best.png"
            shutil.copyfile(src, out / overlay)
            break
    blocks = build_blocks(res, space, data, n_init, plots, overlay)
    md = out / "report.md"
    md.write_text(render_markdown(blocks), encoding="utf-8")
    (out / "report.html").write_text(render_html(blocks, blocks[0][1]), encoding="utf-8")
    return md
