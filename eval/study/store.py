"""Answers of a study in SQLite (WAL mode), safe under a threaded server.

Every answer is committed (autocommit, ``synchronous=FULL``) before the call returns, so an
answer the server acknowledged survives the process being killed. One answer per rater per
trial (UNIQUE): a second answer is refused, the first one stays.
"""

from __future__ import annotations

import sqlite3
import threading
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

DB_FILE = "responses.sqlite"
SCHEMA = """
CREATE TABLE IF NOT EXISTS answers (
    id INTEGER PRIMARY KEY,
    rater TEXT NOT NULL,
    trial TEXT NOT NULL,
    choice TEXT NOT NULL CHECK (choice IN ('left', 'right', 'equal')),
    time_ms INTEGER CHECK (time_ms IS NULL OR time_ms >= 0),
    received TEXT NOT NULL,
    UNIQUE (rater, trial)
)
"""
RATERS = """
CREATE TABLE IF NOT EXISTS raters (
    rater TEXT PRIMARY KEY,
    created TEXT NOT NULL
)
"""


@dataclass(frozen=True)
class Answer:
    rater: str
    trial: str
    choice: str
    time_ms: int | None
    received: str  # ISO 8601, UTC


class AnswerStore:
    """The answers table of one study; methods may be called from any thread.

    The threaded server starts a thread per request, so the store keeps one connection and
    a lock around it (SQLite serialises writers anyway) rather than one per short-lived
    thread; ``busy_timeout`` covers other processes (an export while serving).
    """

    def __init__(self, path: str | Path, busy_timeout_ms: int = 10_000) -> None:
        self.path = Path(path)
        self._lock = threading.Lock()
        self._conn = sqlite3.connect(self.path, timeout=busy_timeout_ms / 1000,
                                     check_same_thread=False, isolation_level=None)
        self._conn.execute(f"PRAGMA busy_timeout={int(busy_timeout_ms)}")
        self._conn.execute("PRAGMA journal_mode=WAL")
        self._conn.execute("PRAGMA synchronous=FULL")
        self._conn.execute(SCHEMA)
        self._conn.execute(RATERS)

    def add(self, rater: str, trial: str, choice: str, time_ms: int | None) -> bool:
        """Store and commit one answer; False (nothing changed) when the rater already
        answered that trial."""
        received = datetime.now(UTC).isoformat(timespec="milliseconds")
        with self._lock:
            cursor = self._conn.execute(
                "INSERT INTO answers (rater, trial, choice, time_ms, received) "
                "VALUES (?, ?, ?, ?, ?) ON CONFLICT (rater, trial) DO NOTHING",
                (rater, trial, choice, time_ms, received))  # autocommit: durable on return
        return cursor.rowcount == 1

    def register(self, rater: str) -> bool:
        """Create the rater (committed); False when it already existed."""
        created = datetime.now(UTC).isoformat(timespec="milliseconds")
        with self._lock:
            cursor = self._conn.execute(
                "INSERT INTO raters (rater, created) VALUES (?, ?) ON CONFLICT DO NOTHING",
                (rater, created))
        return cursor.rowcount == 1

    def known(self, rater: str) -> bool:
        """Whether the rater was created or has answers (studies from before registration)."""
        with self._lock:
            row = self._conn.execute(
                "SELECT 1 FROM raters WHERE rater = ? UNION SELECT 1 FROM answers WHERE "
                "rater = ? LIMIT 1", (rater, rater)).fetchone()
        return row is not None

    def undo(self, rater: str, trial: str, window_s: float) -> bool:
        """Delete the rater's answer to ``trial`` if it is their latest and was received less
        than ``window_s`` seconds ago; True when it was deleted."""
        with self._lock:
            row = self._conn.execute(
                "SELECT id, trial, received FROM answers WHERE rater = ? ORDER BY id DESC "
                "LIMIT 1", (rater,)).fetchone()
            if row is None or row[1] != trial:
                return False
            age = (datetime.now(UTC) - datetime.fromisoformat(row[2])).total_seconds()
            if age > window_s:
                return False
            self._conn.execute("DELETE FROM answers WHERE id = ?", (row[0],))
        return True

    def answered(self, rater: str) -> set[str]:
        """Trials the rater has answered."""
        with self._lock:
            rows = self._conn.execute("SELECT trial FROM answers WHERE rater = ?",
                                      (rater,)).fetchall()
        return {trial for (trial,) in rows}

    def all(self) -> list[Answer]:
        """Every stored answer, in the order received."""
        with self._lock:
            rows = self._conn.execute(
                "SELECT rater, trial, choice, time_ms, received FROM answers ORDER BY id"
            ).fetchall()
        return [Answer(*row) for row in rows]

    def close(self) -> None:
        with self._lock:
            self._conn.close()
