"""Writing the tuned profile through the one profile writer (rangeslam.profiles.text): the parameters,
the sensor, and a `tuning` block of metadata."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from .. import __version__
from ..profiles import text


def _plain(v: Any) -> Any:
    if isinstance(v, float):
        return float(f"{v:.6g}") if abs(v) >= 1e-300 else 0.0
    return v


def write_profile(path: Path, params: dict[str, Any], sensor: str, metadata: dict[str, Any],
                  external: bool = False, sequence: int | None = None, sign_key=None) -> None:
    """params are written as evaluated (ints stay ints; a real on an F32 bound is nudged inside after
    float rounding, so the core accepts the file as written); metadata, rounded to 6 significant
    digits, goes under `tuning`. external: the keys are another system's (not checked).
    sign_key (an Ed25519 private key): the file also gets `signature`, over the binary profile of
    the file as written, read back (what push-profile sends) with `sequence`."""
    from .runners import f32_inside_bounds

    meta = {k: (_plain(v) if not isinstance(v, dict) else {a: _plain(b) for a, b in v.items()})
            for k, v in metadata.items()}
    meta["tool"] = f"tune-profile {__version__}"
    prof = text.TextProfile(params=params if external else f32_inside_bounds(params), sensor=sensor,
                            sequence=sequence, metadata={"tuning": meta}, source=str(path), external=external)
    header = "rangeslam parameter profile written by tune-profile; see docs/tuning.md"
    text.write_profile(path, prof, header=header)
    if sign_key is not None:
        from ..errors import InputError
        from ..profiles import format as pformat
        from ..profiles import signing

        if external:
            raise InputError("--sign: a profile of an external system is not a rangeslam profile")
        blob = pformat.encode(text.read_profile(path).device_profile(), seq=sequence)
        prof.metadata["signature"] = signing.fields(signing.block(sign_key, blob))
        text.write_profile(path, prof, header=header)
