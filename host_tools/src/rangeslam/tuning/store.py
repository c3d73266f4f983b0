"""The trial database (SQLite, one file in the study's directory).

A trial row is written as 'pending' before it is handed to a worker and updated once, to 'complete'
or 'failed', when its result arrives; each step is one transaction. A study killed at any point and
resumed re-runs its pending rows with the same parameters: no trial is lost or duplicated.
"""

from __future__ import annotations

import json
import sqlite3
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .runners import Evaluation

SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS trials (
    id INTEGER PRIMARY KEY,
    kind TEXT NOT NULL,            -- 'trial' (counts toward the budget) | 'baseline' (schema defaults)
    status TEXT NOT NULL,          -- 'pending' | 'complete' | 'failed'
    generator TEXT NOT NULL,       -- 'sobol' | 'gp' | 'default'
    params TEXT NOT NULL,          -- JSON: tuned parameter values (raw units)
    unit TEXT NOT NULL,            -- JSON: the same point in the unit cube
    predicted_mean REAL, predicted_sd REAL,
    value REAL, sem REAL, reason TEXT, detail TEXT, worker TEXT, seconds REAL,
    created REAL NOT NULL, finished REAL
);
"""


@dataclass
class TrialRow:
    id: int
    kind: str
    status: str
    generator: str
    params: dict[str, Any]
    unit: np.ndarray
    predicted_mean: float | None
    predicted_sd: float | None
    value: float | None
    sem: float | None
    reason: str | None
    detail: dict[str, Any]
    worker: str | None
    seconds: float | None

    @property
    def done(self) -> bool:
        return self.status in ("complete", "failed")


class TrialStore:
    def __init__(self, path: Path):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.conn = sqlite3.connect(str(self.path), timeout=30.0)
        self.conn.execute("PRAGMA journal_mode=WAL")
        self.conn.execute("PRAGMA synchronous=FULL")
        with self.conn:
            self.conn.executescript(SCHEMA)

    def close(self) -> None:
        self.conn.close()

    # ------------------------------------------------------------------ meta
    def get_meta(self, key: str) -> Any:
        row = self.conn.execute("SELECT value FROM meta WHERE key = ?", (key,)).fetchone()
        return None if row is None else json.loads(row[0])

    def set_meta(self, key: str, value: Any) -> None:
        with self.conn:
            self.conn.execute("INSERT OR REPLACE INTO meta(key, value) VALUES (?, ?)", (key, json.dumps(value)))

    # ------------------------------------------------------------------ trials
    def add(self, kind: str, generator: str, params: dict[str, Any], unit: np.ndarray,
            predicted_mean: float | None = None, predicted_sd: float | None = None) -> int:
        with self.conn:
            cur = self.conn.execute(
                "INSERT INTO trials(kind, status, generator, params, unit, predicted_mean, predicted_sd, created)"
                " VALUES (?, 'pending', ?, ?, ?, ?, ?, ?)",
                (kind, generator, json.dumps(params), json.dumps([float(x) for x in unit]), predicted_mean,
                 predicted_sd, time.time()))
            return int(cur.lastrowid)

    def finish(self, trial_id: int, ev: Evaluation) -> None:
        detail = {"per_dataset": ev.per_dataset, "runs": ev.runs}
        with self.conn:
            n = self.conn.execute(
                "UPDATE trials SET status = ?, value = ?, sem = ?, reason = ?, detail = ?, worker = ?, seconds = ?,"
                " finished = ? WHERE id = ? AND status = 'pending'",
                ("failed" if ev.failed else "complete", ev.value, ev.sem, ev.reason or None,
                 json.dumps(detail), ev.worker, ev.seconds, time.time(), trial_id)).rowcount
        if n != 1:
            raise RuntimeError(f"trial {trial_id} was not pending")

    def rows(self, kind: str | None = None) -> list[TrialRow]:
        q = ("SELECT id, kind, status, generator, params, unit, predicted_mean, predicted_sd, value, sem, reason,"
             " detail, worker, seconds FROM trials")
        args: tuple[Any, ...] = ()
        if kind is not None:
            q += " WHERE kind = ?"
            args = (kind,)
        out = []
        for r in self.conn.execute(q + " ORDER BY id", args):
            out.append(TrialRow(r[0], r[1], r[2], r[3], json.loads(r[4]), np.array(json.loads(r[5]), float),
                                r[6], r[7], r[8], r[9], r[10], json.loads(r[11]) if r[11] else {}, r[12], r[13]))
        return out
