"""Writing the tuned profile: flat schema keys (what `rangeslam run --profile` reads) plus
`sensor` and a `tuning` block of metadata that loaders ignore."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from .. import __version__


def _plain(v: Any) -> Any:
    if isinstance(v, float):
        return float(f"{v:.6g}") if abs(v) >= 1e-300 else 0.0
    return v


def write_profile(path: Path, params: dict[str, Any], sensor: str, metadata: dict[str, Any]) -> None:
    """params are written as evaluated (ints stay ints, reals rounded to 6 significant digits only in
    the metadata; a real on an F32 bound is nudged inside after float rounding); metadata goes
    under `tuning`."""
    from .runners import f32_inside_bounds  # the core must accept the file as written

    doc: dict[str, Any] = {"sensor": sensor}
    safe = f32_inside_bounds(params)
    doc.update({k: safe[k] for k in sorted(safe)})
    doc["tuning"] = {k: (_plain(v) if not isinstance(v, dict) else {a: _plain(b) for a, b in v.items()})
                     for k, v in metadata.items()}
    doc["tuning"]["tool"] = f"tune-profile {__version__}"
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    header = "# rangeslam parameter profile (schema keys) written by tune-profile; see docs/tuning.md\n"
    path.write_text(header + yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
