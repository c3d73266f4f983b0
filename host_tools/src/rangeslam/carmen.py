"""Reading (and writing) CARMEN laser logs in Python: plain text or gzip (recognised by its magic bytes).

It accepts and skips lines by the same rules as the C reader (host_tools/native/src/log_carmen.c),
so scan *i* here is scan *i* of `rangeslam run` and of its trajectory file.

Layouts parsed (one message per line; each ends with ``ipc_timestamp ipc_hostname logger_timestamp``,
and ``ipc_timestamp`` in seconds is the stamp used; a stamp <= 0 counts as missing)::

    FLASER n r_1..r_n x y theta odom_x odom_y odom_theta ts host logger_ts
    ROBOTLASER1 laser_type start_angle fov angular_resolution max_range accuracy remission_mode
                n r_1..r_n m e_1..e_m laser_x laser_y laser_theta robot_x robot_y robot_theta
                laser_tv laser_rv forward_safety_dist side_safety_dist turn_axis ts host logger_ts
    RAWLASER1..4 laser_type start_angle fov angular_resolution max_range accuracy remission_mode
                n r_1..r_n m e_1..e_m ts host logger_ts
    ODOM x y theta tv rv accel ts host logger_ts

ROBOTLASER1 angles are radians, beam i at ``start_angle + i * angular_resolution``; m is 0 (no
remissions) or n. FLASER covers 180 degrees from -90: increment 180/n degrees for an even n,
180/(n-1) for an odd n. The *reference* pose of a scan is FLASER ``x y theta`` or ROBOTLASER1
``robot_x robot_y robot_theta`` (ground truth or a corrected pose: never an input to SLAM); its
*odometry* is FLASER ``odom_*`` or the ODOM stream. Ignored: PARAM (but ``robot_front_laser_max``),
SYNC, NEFF, TRUEPOS, RLASER, other upper-case message types, ``#`` comments, blank lines. Malformed
lines are skipped and listed. A stamp of exactly 0 on the first record of its stream (scans, ODOM)
is a simulator's epoch, kept; later zeros are missing.

Maximum range, as the C reader decides it (:attr:`CarmenScan.max_range`, 0 = none): the message's
``max_range`` field when positive, else the last ``PARAM robot_front_laser_max``, else a no-return
code found in the data (:func:`infer_no_return_code`). Readings at or beyond it are no return.
Remissions stay real numbers in the log's own units.

Writers (:func:`format_robotlaser1`, :func:`format_odom`) produce exactly the layout above.
"""

from __future__ import annotations

import gzip
import io
import itertools
import math
import re
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

import numpy as np

from .errors import InputError
from .evaluation.transform import wrap_angle

_IGNORED = {"PARAM", "SYNC", "NEFF", "TRUEPOS", "RLASER", "ROBOTLASER2", "LASER1", "LASER2", "LASER3",
            "LASER4"}
_KEYWORD = re.compile(r"^[A-Z][A-Z0-9_]*$")
_RAWLASER = re.compile(r"^RAWLASER[1-4]$")

Pose = tuple[float, float, float]


@dataclass
class CarmenScan:
    """One laser message. ``ranges`` in metres (NaN for NaN/negative/inf values, as in the C reader)."""

    index: int
    line: int
    kind: str
    stamp: float | None
    angle_min: float
    angle_increment: float
    ranges: np.ndarray
    remissions: np.ndarray | None = None
    max_range: float = 0.0
    max_range_source: str = "none"  # message | param | inferred | none
    reference: Pose | None = None
    own_odom: Pose | None = None
    laser_pose: Pose | None = None
    odom_before: int = 0  # number of ODOM records that precede this scan


@dataclass
class OdomRecord:
    line: int
    stamp: float | None
    pose: Pose


@dataclass
class CarmenLog:
    path: Path
    scans: list[CarmenScan]
    odom: list[OdomRecord]
    skipped: list[tuple[int, str]] = field(default_factory=list)  # (line, reason)
    lines: int = 0

    def reference_poses(self, frame: str = "robot") -> np.ndarray:
        """N x 3 reference poses of the scans; InputError when a scan has none. frame "laser" takes
        the ROBOTLASER1 laser pose instead of the robot pose (FLASER x y theta is the laser pose)."""
        if frame not in ("robot", "laser"):
            raise InputError(f"unknown reference frame '{frame}' (robot or laser)")
        missing = [s.line for s in self.scans if s.reference is None]
        if missing:
            raise InputError(f"{self.path}: {len(missing)} scans carry no reference pose "
                             f"(first at line {missing[0]}); only FLASER and ROBOTLASER1 do")
        rows = [s.laser_pose if frame == "laser" and s.laser_pose is not None else s.reference
                for s in self.scans]
        return np.array(rows, dtype=float).reshape(-1, 3)

    def sensor_offsets(self) -> np.ndarray:
        """N x 3 laser pose in the robot frame (ROBOTLASER1 laser vs robot pose; else zero)."""
        out = np.zeros((len(self.scans), 3))
        for i, s in enumerate(self.scans):
            if s.laser_pose is not None and s.reference is not None:
                (lx, ly, lt), (rx, ry, rt) = s.laser_pose, s.reference
                c, sn = math.cos(rt), math.sin(rt)
                out[i] = (c * (lx - rx) + sn * (ly - ry), -sn * (lx - rx) + c * (ly - ry), wrap_angle(lt - rt))
        return out

    def stamps(self) -> np.ndarray:
        return np.array([s.stamp if s.stamp is not None else math.nan for s in self.scans], dtype=float)

    def odometry_poses(self, hold_max_s: float = 1.0) -> tuple[np.ndarray, str]:
        """Odometry at each scan, as the C reader's AUTO policy gives it, and the policy used
        ("stamps" or "line-order"). Rows of NaN where a scan has no odometry."""
        out = np.full((len(self.scans), 3), math.nan)
        if self._stamps_usable(hold_max_s):
            t = np.array([o.stamp for o in self.odom], dtype=float)
            poses = np.array([o.pose for o in self.odom], dtype=float)
            for i, s in enumerate(self.scans):
                ts = float(s.stamp)  # type: ignore[arg-type]
                if ts <= t[0] or ts >= t[-1]:
                    k = 0 if ts <= t[0] else len(t) - 1
                    if abs(ts - t[k]) <= hold_max_s:
                        out[i] = poses[k]
                    continue
                k = int(np.searchsorted(t, ts, side="right")) - 1
                if t[k] == ts:
                    out[i] = poses[k]
                    continue
                a = (ts - t[k]) / (t[k + 1] - t[k])
                dth = wrap_angle(poses[k + 1, 2] - poses[k, 2])
                out[i] = (poses[k, 0] + a * (poses[k + 1, 0] - poses[k, 0]),
                          poses[k, 1] + a * (poses[k + 1, 1] - poses[k, 1]),
                          wrap_angle(poses[k, 2] + a * dth))
            return out, "stamps"
        for i, s in enumerate(self.scans):
            if s.own_odom is not None:
                out[i] = s.own_odom
            elif s.odom_before > 0:
                out[i] = self.odom[s.odom_before - 1].pose
        return out, "line-order"

    def _stamps_usable(self, hold_max_s: float) -> bool:
        if len(self.odom) < 2:
            return False
        ot = [o.stamp for o in self.odom]
        st = [s.stamp for s in self.scans]
        for seq in (ot, st):
            if any(v is None for v in seq):
                return False
            if any(b <= a for a, b in itertools.pairwise(seq)):  # type: ignore[operator]
                return False
        lo, hi = ot[0], ot[-1]
        return all(lo - hold_max_s <= v <= hi + hold_max_s for v in st)  # type: ignore[operator]


def open_text(path: str | Path) -> IO[str]:
    """Opens a plain or gzip text file (gzip recognised by its magic bytes, not by the name)."""
    p = Path(path)
    try:
        with open(p, "rb") as f:
            magic = f.read(2)
    except OSError as exc:
        raise InputError(f"{p}: cannot open: {exc.strerror or exc}") from exc
    if magic == b"\x1f\x8b":
        return io.TextIOWrapper(gzip.open(p, "rb"), encoding="utf-8", errors="replace")
    return open(p, encoding="utf-8", errors="replace")


def _stamp(tok: str, first: bool = False) -> float | None:
    v = float(tok)
    if v == 0.0 and first:
        return 1e-6  # the C reader's 1 us: a simulator's epoch, not a missing stamp
    return v if math.isfinite(v) and 0.0 < v <= 1e12 else None


# A largest range value repeated at least this often, and more than twice as often as all ranges
# within 1 % below it, is a no-return code (SICK 81.91 m, a driver's max_range + 1), as in the C reader.
_PILE_MIN = 10


def infer_no_return_code(ranges: np.ndarray) -> float:
    """The no-return code in the ranges of scans that declare no maximum range, or 0."""
    r = ranges[np.isfinite(ranges) & (ranges > 0.0)].astype(np.float32)
    if r.size == 0:
        return 0.0
    top = r.max()
    at_top = int(np.count_nonzero(r == top))
    # 1 cm bins, as the C reader's histogram counts them
    bins = np.minimum(np.floor(r.astype(float) / 0.01), 39999)
    lo, hi = math.floor(min(0.99 * float(top) / 0.01, 39999)), math.floor(min(float(top) / 0.01, 39999))
    below = int(np.count_nonzero((bins >= lo) & (bins <= hi))) - at_top
    return float(top) if at_top >= _PILE_MIN and at_top > 2 * below else 0.0


def _ranges(toks: Sequence[str]) -> np.ndarray:
    r = np.array([float(t) for t in toks], dtype=float)
    r[~np.isfinite(r) | (r < 0.0)] = math.nan
    return r


def _count(tok: str) -> int:
    if not tok.isdigit():
        raise ValueError(f"'{tok[:20]}' is not a count")
    return int(tok)


def _parse_scan(toks: list[str], first: bool = False) -> tuple[str, dict] | tuple[str, str]:
    """('scan', fields) or ('bad', reason)."""
    kw, nt = toks[0], len(toks)
    try:
        if kw == "FLASER":
            if nt < 2:
                return "bad", "FLASER truncated"
            n = _count(toks[1])
            if nt != n + 11:
                return "bad", (f"FLASER {'truncated' if nt < n + 11 else 'beam count does not match'}: "
                              f"{nt} tokens, {n + 11} {'needed' if nt < n + 11 else 'expected'}")
            if n == 0:
                return "bad", "FLASER with no beam"
            f = [float(t) for t in toks[n + 2:n + 9]]
            inc = math.pi / (n if n % 2 == 0 else n - 1)
            return "scan", {"kind": "FLASER", "ranges": _ranges(toks[2:n + 2]), "reference": tuple(f[0:3]),
                                "own_odom": tuple(f[3:6]), "stamp": _stamp(toks[n + 8], first), "angle_min": -math.pi / 2,
                                "angle_increment": inc}
        robot = kw == "ROBOTLASER1"
        if nt < 10:
            return "bad", f"{kw} truncated: {nt} tokens"
        n = _count(toks[8])
        if nt < n + 10:
            return "bad", f"{kw} truncated: {nt} tokens, {n + 10} needed"
        m = _count(toks[9 + n])
        need = n + m + 10 + (14 if robot else 3)
        if nt != need:
            return "bad", (f"{kw} {'truncated' if nt < need else 'beam count does not match'}: "
                          f"{nt} tokens, {need} {'needed' if nt < need else 'expected'}")
        if m not in (0, n):
            return "bad", f"{kw} has {m} remissions for {n} beams"
        if n == 0:
            return "bad", f"{kw} with no beam"
        cfg = [float(t) for t in toks[2:6]]
        fields: dict = {"kind": kw, "ranges": _ranges(toks[9:9 + n]), "angle_min": cfg[0], "angle_increment": cfg[2],
                            "max_range": cfg[3] if math.isfinite(cfg[3]) and cfg[3] > 0.0 else 0.0,
                            "stamp": _stamp(toks[nt - 3], first)}
        fields["max_range_source"] = "message" if fields["max_range"] > 0.0 else "none"
        if m:
            fields["remissions"] = np.array([float(t) for t in toks[10 + n:10 + n + m]], dtype=float)
        if robot:
            p = [float(t) for t in toks[10 + n + m:16 + n + m]]
            fields["laser_pose"] = tuple(p[0:3])
            fields["reference"] = tuple(p[3:6])
        return "scan", fields
    except ValueError as exc:
        return "bad", f"{kw}: {exc}"


def iter_messages(path: str | Path) -> Iterator[tuple[int, str, list[str]]]:
    """(line number, keyword, tokens) for every non-blank, non-comment line."""
    with open_text(path) as f:
        try:
            for lineno, raw in enumerate(f, start=1):
                toks = raw.split()
                if not toks or toks[0].startswith("#"):
                    continue
                yield lineno, toks[0], toks
        except (EOFError, gzip.BadGzipFile, OSError):
            return  # compressed data ends early: the lines before it stand, as in the C reader


def read_carmen(path: str | Path) -> CarmenLog:
    """Reads a whole CARMEN log. InputError when it cannot be read or holds no scan."""
    log = CarmenLog(path=Path(path), scans=[], odom=[])
    param_max = 0.0
    for lineno, kw, toks in iter_messages(path):
        log.lines = lineno
        if kw == "FLASER" or kw == "ROBOTLASER1" or _RAWLASER.match(kw):
            status, res = _parse_scan(toks, first=not log.scans)
            if status == "bad":
                log.skipped.append((lineno, str(res)))
                continue
            assert isinstance(res, dict)
            if not res.get("max_range") and param_max > 0.0:
                res["max_range"], res["max_range_source"] = param_max, "param"
            log.scans.append(CarmenScan(index=len(log.scans), line=lineno, odom_before=len(log.odom), **res))
        elif kw == "ODOM":
            if len(toks) != 10:
                log.skipped.append((lineno, f"ODOM with {len(toks)} tokens, 10 expected"))
                continue
            try:
                x, y, th = (float(t) for t in toks[1:4])
                [float(t) for t in toks[4:7]]
                st = _stamp(toks[7], first=not log.odom)
            except ValueError as exc:
                log.skipped.append((lineno, f"ODOM: {exc}"))
                continue
            if not all(math.isfinite(v) for v in (x, y, th)):
                log.skipped.append((lineno, "ODOM pose is not finite"))
                continue
            log.odom.append(OdomRecord(lineno, st, (x, y, th)))
        elif kw == "PARAM" and len(toks) >= 3 and toks[1] == "robot_front_laser_max":
            try:
                v = float(toks[2])
            except ValueError:
                continue
            if math.isfinite(v) and v > 0.0:
                param_max = v
        elif kw in _IGNORED or _KEYWORD.match(kw):
            continue
        else:
            log.skipped.append((lineno, f"garbage: '{kw[:24]}' is not a message type"))
    if not log.scans:
        raise InputError(f"{path}: no usable scan (FLASER, ROBOTLASER1 or RAWLASER) in {log.lines} lines")
    undeclared = [s for s in log.scans if s.max_range <= 0.0]
    if undeclared:
        code = infer_no_return_code(np.concatenate([s.ranges for s in undeclared]))
        for s in undeclared if code > 0.0 else []:
            s.max_range, s.max_range_source = code, "inferred"
    return log


def _num(v: float) -> str:
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    return f"{float(v):.6f}".rstrip("0").rstrip(".") if math.isfinite(float(v)) else "nan"


def format_robotlaser1(stamp: float, ranges: Sequence[float], angle_min: float, angle_increment: float,
                       max_range: float, laser_pose: Pose, robot_pose: Pose, *,
                       remissions: Sequence[float] | None = None, laser_type: int = 0,
                       accuracy: float = 0.01, remission_mode: int = 0, host: str = "sim") -> str:
    """One ROBOTLASER1 line (newline included) in exactly the layout read above. Ranges in metres,
    angles in radians; fov is written as increment * (n - 1). tv, rv and the safety fields are 0."""
    n = len(ranges)
    rem = list(remissions) if remissions is not None else []
    if rem and len(rem) != n:
        raise InputError(f"{len(rem)} remissions for {n} beams")
    fov = angle_increment * (n - 1)
    parts = ["ROBOTLASER1", str(laser_type), _num(angle_min), _num(fov), _num(angle_increment), _num(max_range),
             _num(accuracy), str(remission_mode), str(n), *(f"{float(r):.4f}" for r in ranges), str(len(rem)),
             *(_num(e) for e in rem), *(_num(v) for v in laser_pose), *(_num(v) for v in robot_pose),
             "0", "0", "0", "0", "0", f"{stamp:.6f}", host, f"{stamp:.6f}"]
    return " ".join(parts) + "\n"


def format_odom(stamp: float, pose: Pose, tv: float = 0.0, rv: float = 0.0, host: str = "sim") -> str:
    """One ODOM line (newline included)."""
    return " ".join(["ODOM", *(_num(v) for v in pose), _num(tv), _num(rv), "0", f"{stamp:.6f}", host,
                     f"{stamp:.6f}"]) + "\n"
