"""The run store: one SQLite database per evolution run (``DIR/run.sqlite``).

Pipeline stage: evolution writes here after every generation; ``btc runs``, the
analysis tools and ``btc evolve --resume`` read it back. The whole history is
queryable: every individual (parents, operator, tree text; inserted once), every
island's population at every generation with its fitness statistics, the
migrations, and the in-swarm experiment's real-swarm segments. Trajectory logs
are files next to the database (``DIR/logs/``).

A generation is written as ONE transaction (``BEGIN IMMEDIATE`` ... ``COMMIT``
in WAL mode), so a crash, even ``kill -9``, never leaves a half-written
generation: after reopening, a generation is either wholly there or absent.
The schema is described in ``docs/store.md``.
"""

from __future__ import annotations

import json
import math
import os
import re
import socket
import sqlite3
import threading
from collections.abc import Iterable, Iterator
from datetime import datetime, timezone
from pathlib import Path
from types import TracebackType
from typing import Any

from btlang.errors import BtlangError
from btlang.evolution.individual import Individual, tree_text
from btlang.evolution.transport import Migrant

DB_NAME = "run.sqlite"
LOGS_DIR = "logs"
SCHEMA_VERSION = 2  # 2: + fresh_evaluations (a version-1 store is migrated on open)
REMOTE_OPERATOR = "remote"  # an individual known here only as a migrant heard from another island
SQLITE_MAGIC = b"SQLite format 3\x00"  # the first 16 bytes of every SQLite database file
BUSY_TIMEOUT_MS = 10_000  # readers (btc runs) may overlap a writer

SCHEMA = """
CREATE TABLE schema_version (version INTEGER NOT NULL);
CREATE TABLE runs (
    id INTEGER PRIMARY KEY CHECK (id = 1),
    config TEXT NOT NULL,
    seed INTEGER,
    started TEXT NOT NULL,
    updated TEXT NOT NULL,
    status TEXT NOT NULL
);
CREATE TABLE islands (
    island INTEGER PRIMARY KEY,
    host TEXT NOT NULL,
    joined TEXT NOT NULL
);
CREATE TABLE individuals (
    id INTEGER PRIMARY KEY,
    island INTEGER NOT NULL,
    born_generation INTEGER,
    parents TEXT NOT NULL,
    operator TEXT NOT NULL,
    tree TEXT NOT NULL
);
CREATE TABLE generations (
    island INTEGER NOT NULL,
    generation INTEGER NOT NULL,
    best_id INTEGER,
    mean_fitness REAL,
    best_fitness REAL,
    wall_time REAL,
    sims_per_s REAL,
    pop_size INTEGER NOT NULL,
    stats TEXT NOT NULL,
    recorded TEXT NOT NULL,
    PRIMARY KEY (island, generation)
);
CREATE TABLE population (
    island INTEGER NOT NULL,
    generation INTEGER NOT NULL,
    slot INTEGER NOT NULL,
    individual_id INTEGER NOT NULL REFERENCES individuals(id),
    n_evals INTEGER NOT NULL,
    mean REAL,
    var REAL,
    PRIMARY KEY (island, generation, slot)
);
CREATE INDEX population_by_individual ON population (individual_id);
CREATE TABLE migrations (
    generation INTEGER NOT NULL,
    to_island INTEGER NOT NULL,
    from_island INTEGER NOT NULL,
    individual_id INTEGER NOT NULL,
    source_generation INTEGER,
    n_evals INTEGER,
    mean REAL,
    var REAL
);
CREATE INDEX migrations_by_generation ON migrations (to_island, generation);
CREATE TABLE segments (
    segment INTEGER PRIMARY KEY,
    t_start REAL NOT NULL,
    t_end REAL NOT NULL,
    f_real REAL,
    trees TEXT NOT NULL,
    log_path TEXT
);
CREATE TABLE checkpoints (
    island INTEGER NOT NULL,
    generation INTEGER NOT NULL,
    state BLOB NOT NULL,
    PRIMARY KEY (island, generation)
);
""" + "\n"

# Schema version 2: the fresh (held-out) evaluations of candidates (btlang.evolution.fresh).
# One call of record_fresh is one `evaluation` (a batch number), written in one transaction.
FRESH_SCHEMA = """
CREATE TABLE fresh_evaluations (
    evaluation INTEGER NOT NULL,
    individual_id INTEGER NOT NULL,
    tree TEXT NOT NULL,
    source TEXT NOT NULL,
    ea_fitness REAL,
    ea_n_evals INTEGER,
    n INTEGER NOT NULL,
    mean REAL,
    std REAL,
    ci95 REAL,
    seed INTEGER NOT NULL,
    start TEXT NOT NULL,
    robots INTEGER NOT NULL,
    seconds REAL NOT NULL,
    profile TEXT NOT NULL,
    recorded TEXT NOT NULL,
    PRIMARY KEY (evaluation, individual_id)
);
"""
SCHEMA += FRESH_SCHEMA
TABLES = tuple(re.findall(r"CREATE TABLE (\w+)", SCHEMA))  # every table a store of this version has
# How a store of an older version is brought up to SCHEMA_VERSION: from version v, run
# MIGRATIONS[v] (one transaction with the version update), then v + 1, ...
# `checkpoints` is unused (runs resume from their checkpoint.json); it stays in the schema so
# that a btlang of this schema version that still writes it can share a store with this one.
MIGRATIONS = {1: FRESH_SCHEMA}

# JSON columns and the JSON type their every value must have.
JSON_COLUMNS = {("runs", "config"): "object", ("generations", "stats"): "object",
                ("individuals", "parents"): "array", ("segments", "trees"): "array"}


def _row_checks(schema: str) -> dict[str, str]:
    """Per table, an SQL condition true of a row whose values have the types the schema declares
    (INTEGER an integer, REAL a number, TEXT text, NULL only where allowed; JSON_COLUMNS valid
    JSON of their kind): what a store opened from a file is checked against, since SQLite itself
    keeps any value in any column."""
    kinds = {"INTEGER": ("'integer'",), "REAL": ("'real'", "'integer'"), "TEXT": ("'text'",)}
    checks: dict[str, str] = {}
    for table, body in re.findall(r"CREATE TABLE (\w+) \((.*?)\);\n", schema, re.S):
        conditions = []
        for line in body.splitlines():
            m = re.match(r"\s*(\w+) (INTEGER|REAL|TEXT|BLOB)\b(.*)", line)
            if m is None or m[2] == "BLOB":
                continue
            column, kind, rest = m[1], m[2], m[3]
            allowed = kinds[kind] + (() if "NOT NULL" in rest or "PRIMARY KEY" in rest else ("'null'",))
            conditions.append(f"typeof({column}) IN ({', '.join(allowed)})")
            if (table, column) in JSON_COLUMNS:
                conditions.append(f"(json_valid({column}) AND json_type({column}) = "
                                  f"'{JSON_COLUMNS[table, column]}')")
        checks[table] = " AND ".join(conditions)
    return checks


ROW_CHECKS = _row_checks(SCHEMA)

# An individual of a recorded population is inserted once; if a migrant placeholder
# ("remote") came first (the source island records after the island it migrated to), the
# real row replaces the placeholder.
INSERT_INDIVIDUAL = (
    "INSERT INTO individuals (id, island, born_generation, parents, operator, tree) "
    "VALUES (?, ?, ?, ?, ?, ?) ON CONFLICT(id) DO UPDATE SET island = excluded.island, "
    "born_generation = excluded.born_generation, parents = excluded.parents, "
    "operator = excluded.operator, tree = excluded.tree "
    f"WHERE individuals.operator = '{REMOTE_OPERATOR}'"
)
INSERT_REMOTE = (
    "INSERT OR IGNORE INTO individuals (id, island, born_generation, parents, operator, tree) "
    "VALUES (?, ?, NULL, '[]', ?, ?)"
)
# Stats keys that get their own column in `generations`; the rest go to its JSON column.
STAT_COLUMNS = ("mean_fitness", "best_fitness", "wall_time", "sims_per_s")


class StoreError(BtlangError):
    """A run store that is missing, corrupt, of another schema version, or misused."""


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def _real(x: Any) -> float | None:
    """A finite float for SQLite, or None (NaN/inf/None are stored as NULL)."""
    if x is None:
        return None
    f = float(x)
    return f if math.isfinite(f) else None


def _born(ind: Individual, recorded_at: int) -> int:
    """The generation an individual was born in (``born``), else the generation it is first
    recorded in."""
    return recorded_at if ind.born is None else int(ind.born)


def db_path(run: str | os.PathLike[str]) -> Path:
    """The database of RUN: RUN itself if it is a file, else RUN/run.sqlite."""
    p = Path(run)
    return p if p.is_file() else p / DB_NAME


def find_runs(folder: str | os.PathLike[str], max_depth: int = 3) -> list[Path]:
    """Run directories (those holding run.sqlite) under ``folder``, sorted."""
    root = Path(folder)
    found: list[Path] = []

    def walk(d: Path, level: int) -> None:
        if (d / DB_NAME).is_file():
            found.append(d)
        if level >= max_depth:
            return
        try:
            subdirs = sorted(c for c in d.iterdir() if c.is_dir() and not c.name.startswith("."))
        except OSError:
            return
        for c in subdirs:
            walk(c, level + 1)

    walk(root, 0)
    return found


class RunStore:
    """One run's database. Create with ``RunStore.create``, reopen with ``RunStore.open``."""

    def __init__(self, directory: Path, conn: sqlite3.Connection):
        self.directory = directory
        self._conn = conn
        self._lock = threading.Lock()
        self._known_ids: set[int] = set()  # individuals this process has seen committed

    # ---- opening -------------------------------------------------------------------------

    @staticmethod
    def _connect(path: Path, journal: bool = True) -> sqlite3.Connection:
        """A connection to the store in ``path``; ``journal``: switch it to WAL (what writing
        needs), which changes the file, so ``open`` does it only once the file is a run store."""
        conn = sqlite3.connect(str(path), isolation_level=None, check_same_thread=False)
        conn.row_factory = sqlite3.Row
        conn.execute(f"PRAGMA busy_timeout = {BUSY_TIMEOUT_MS}")
        if journal:
            RunStore._journal(conn)
        return conn

    @staticmethod
    def _journal(conn: sqlite3.Connection) -> None:
        conn.execute("PRAGMA journal_mode = WAL")
        conn.execute("PRAGMA synchronous = NORMAL")
        conn.execute("PRAGMA foreign_keys = ON")

    @classmethod
    def create(cls, directory: str | os.PathLike[str], config: dict) -> RunStore:
        """A new run in ``directory`` (created if needed) with its config (a JSON object)."""
        d = Path(directory)
        path = d / DB_NAME
        if path.exists():
            raise StoreError(f"{path}: a run store already exists (open it, or resume the run)")
        try:
            config_text = json.dumps(config, sort_keys=True)
        except (TypeError, ValueError) as e:
            raise StoreError(f"run config is not JSON-serialisable: {e}") from None
        try:
            d.mkdir(parents=True, exist_ok=True)
            (d / LOGS_DIR).mkdir(exist_ok=True)
        except OSError as e:
            raise StoreError(f"{d}: cannot create run directory: {e.strerror}") from None
        # Build the schema in a temporary file, then move it into place: a crash
        # during creation never leaves a half-made run.sqlite.
        tmp = d / f".{DB_NAME}.{os.getpid()}.tmp"
        tmp.unlink(missing_ok=True)
        conn = sqlite3.connect(str(tmp), isolation_level=None)
        try:
            conn.executescript("BEGIN;" + SCHEMA + "COMMIT;")
            now = _now()
            seed = config.get("seed") if isinstance(config, dict) else None
            conn.execute("INSERT INTO schema_version VALUES (?)", (SCHEMA_VERSION,))
            conn.execute(
                "INSERT INTO runs (id, config, seed, started, updated, status) VALUES (1, ?, ?, ?, ?, ?)",
                (config_text, int(seed) if isinstance(seed, int) else None, now, now, "running"),
            )
        finally:
            conn.close()
        os.replace(tmp, path)
        return cls(d, cls._connect(path))

    @classmethod
    def open(cls, directory: str | os.PathLike[str]) -> RunStore:
        """An existing run (``directory`` or its run.sqlite)."""
        path = db_path(directory)
        if not path.is_file():
            raise StoreError(f"{directory}: no run store here (expected {path})")
        try:
            with open(path, "rb") as f:
                head = f.read(len(SQLITE_MAGIC))
        except OSError as e:
            raise StoreError(f"{path}: cannot read: {e.strerror}") from None
        if head != SQLITE_MAGIC:  # an empty or foreign file: SQLite would make it a database
            raise StoreError(f"{path}: not a readable run store: not an SQLite database")
        try:
            conn = cls._connect(path, journal=False)
            row = conn.execute("SELECT version FROM schema_version").fetchone()
        except sqlite3.DatabaseError as e:
            raise StoreError(f"{path}: not a readable run store: {e}") from None
        found = None if row is None else row[0]
        if found in MIGRATIONS:
            try:
                cls._migrate(conn, found)
            except sqlite3.DatabaseError as e:
                conn.close()
                raise StoreError(f"{path}: cannot migrate schema version {found}: {e}") from None
        elif found != SCHEMA_VERSION:
            conn.close()
            raise StoreError(f"{path}: schema version {found}, this btlang reads {SCHEMA_VERSION}")
        problem = cls._damage(conn)
        if problem:
            conn.close()
            raise StoreError(f"{path}: damaged run store: {problem}")
        cls._journal(conn)
        return cls(path.parent, conn)

    @staticmethod
    def _damage(conn: sqlite3.Connection) -> str | None:
        """What makes an opened store unusable (a table of the schema missing, no run row, a row
        whose values are not of the kinds the schema declares: ``ROW_CHECKS``), or None; read once
        on open, so that every later query may trust the schema and the kinds of its values."""
        try:
            tables = {r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
            missing = sorted(set(TABLES) - tables)
            if missing:
                return f"no table {', '.join(missing)}"
            if conn.execute("SELECT count(*) FROM runs").fetchone()[0] != 1:
                return "no run row (table runs)"
            for (config,) in conn.execute("SELECT config FROM runs"):
                if not isinstance(json.loads(config), dict):
                    return "the run's config is not a JSON object"
            for table, condition in ROW_CHECKS.items():
                bad = conn.execute(f"SELECT rowid FROM {table} WHERE NOT ({condition}) LIMIT 1").fetchone()
                if bad is not None:
                    return f"a row of table {table} holds values of the wrong kind (row {bad[0]})"
        except (sqlite3.DatabaseError, ValueError, TypeError) as e:
            return str(e).splitlines()[0] if str(e) else type(e).__name__
        return None

    @staticmethod
    def _migrate(conn: sqlite3.Connection, version: int) -> None:
        """Bring a store of an older schema version up to SCHEMA_VERSION, one version per
        transaction (a concurrent opener that migrated first is noticed and skipped)."""
        while version != SCHEMA_VERSION:
            conn.execute("BEGIN IMMEDIATE")
            try:
                now = conn.execute("SELECT version FROM schema_version").fetchone()[0]
                if now == version:
                    # statement by statement: executescript would COMMIT first
                    for statement in MIGRATIONS[version].split(";"):
                        if statement.strip():
                            conn.execute(statement)
                    conn.execute("UPDATE schema_version SET version = ?", (version + 1,))
                conn.execute("COMMIT")
            except BaseException:
                conn.execute("ROLLBACK")
                raise
            version = version + 1 if now == version else int(now)
            if version not in MIGRATIONS and version != SCHEMA_VERSION:
                raise sqlite3.DatabaseError(f"unknown schema version {version}")

    def close(self, status: str | None = "finished") -> None:
        """Close the store; ``status`` (default "finished") is written to the run first.
        Pass ``status=None`` to leave it unchanged (e.g. a read-only query)."""
        if self._conn is None:
            return
        if status is not None:
            self.set_status(status)
        self._conn.close()
        self._conn = None  # type: ignore[assignment]

    def __enter__(self) -> RunStore:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close("finished" if exc_type is None else "interrupted")

    @property
    def logs_dir(self) -> Path:
        d = self.directory / LOGS_DIR
        d.mkdir(exist_ok=True)
        return d

    # ---- writing -------------------------------------------------------------------------

    def _transaction(self) -> _Transaction:
        return _Transaction(self._conn, self._lock)

    def set_status(self, status: str) -> None:
        with self._transaction() as c:
            c.execute("UPDATE runs SET status = ?, updated = ? WHERE id = 1", (status, _now()))

    def add_island(self, island: int, host: str | None = None) -> None:
        """Register an island (idempotent; a restarted island updates its host)."""
        host = host or socket.gethostname()
        with self._transaction() as c:
            c.execute(
                "INSERT INTO islands (island, host, joined) VALUES (?, ?, ?) "
                "ON CONFLICT(island) DO UPDATE SET host = excluded.host",
                (int(island), str(host), _now()),
            )

    def record_generation(
        self,
        island: int,
        generation: int,
        population: Iterable[Individual],
        best_id: int | None,
        migrants_in: Iterable[Migrant] = (),
        stats: dict | None = None,
    ) -> None:
        """Write one island's generation as ONE transaction.

        ``population``: the island's ``Individual``s in slot order; new ones are inserted once.
        ``migrants_in``: the ``Migrant``s that entered the population this generation.
        ``stats``: mean_fitness, best_fitness, wall_time, sims_per_s (columns; mean and best
        default to the population's mean of means and the best individual's mean) plus any
        other JSON values. Recording a generation that is already there
        replaces it (a resumed run redoing the generation a crash interrupted).
        """
        island, generation = int(island), int(generation)
        stats = dict(stats or {})
        new_ids: set[int] = set()
        rows: list[tuple] = []
        with self._transaction() as c:
            for table in ("population", "generations"):
                c.execute(f"DELETE FROM {table} WHERE island = ? AND generation = ?", (island, generation))
            c.execute("DELETE FROM migrations WHERE to_island = ? AND generation = ?", (island, generation))
            means: list[float] = []
            best_mean: float | None = None
            pop_size = 0
            for slot, ind in enumerate(population):
                ind_id = int(ind.id)
                if ind_id not in self._known_ids and ind_id not in new_ids:  # printing trees is costly
                    c.execute(
                        INSERT_INDIVIDUAL,
                        (ind_id, island, _born(ind, generation), json.dumps([int(p) for p in ind.parents]),
                         str(ind.operator), tree_text(ind.tree)),
                    )
                    new_ids.add(ind_id)
                mean = _real(ind.mean)
                rows.append((island, generation, slot, ind_id, int(ind.n_evals), mean, _real(ind.var)))
                if mean is not None:
                    means.append(mean)
                if best_id is not None and ind_id == int(best_id):
                    best_mean = mean
                pop_size += 1
            c.executemany(
                "INSERT INTO population (island, generation, slot, individual_id, n_evals, mean, var) "
                "VALUES (?, ?, ?, ?, ?, ?, ?)", rows)
            for m in migrants_in:
                c.execute(INSERT_REMOTE, (int(m.id), int(m.source_island), REMOTE_OPERATOR, str(m.tree_text)))
                c.execute(
                    "INSERT INTO migrations (generation, to_island, from_island, individual_id, "
                    "source_generation, n_evals, mean, var) VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
                    (generation, island, int(m.source_island), int(m.id), int(m.generation),
                     int(m.n_evals), _real(m.mean), _real(m.var)),
                )
            stats.setdefault("mean_fitness", sum(means) / len(means) if means else None)
            stats.setdefault("best_fitness", best_mean)
            extra = {k: v for k, v in stats.items() if k not in STAT_COLUMNS}
            try:
                extra_text = json.dumps(extra, sort_keys=True, default=float)
            except (TypeError, ValueError) as e:
                raise StoreError(f"generation stats are not JSON-serialisable: {e}") from None
            c.execute(
                "INSERT INTO generations (island, generation, best_id, mean_fitness, best_fitness, "
                "wall_time, sims_per_s, pop_size, stats, recorded) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                (island, generation, None if best_id is None else int(best_id),
                 *(_real(stats.get(k)) for k in STAT_COLUMNS), pop_size, extra_text, _now()),
            )
            c.execute("UPDATE runs SET updated = ? WHERE id = 1", (_now(),))
        self._known_ids |= new_ids  # only once committed

    def record_segment(
        self,
        segment: int,
        t_start: float,
        t_end: float,
        f_real: float | None,
        tree_texts: Iterable[str],
        log_path: str | os.PathLike[str] | None = None,
    ) -> None:
        """One real-swarm segment of the in-swarm experiment (replaces a re-recorded one).
        ``log_path`` is stored relative to the run directory when it lies inside it."""
        rel: str | None = None
        if log_path is not None:
            p = Path(log_path)
            try:
                rel = str(p.resolve().relative_to(self.directory.resolve()))
            except ValueError:
                rel = str(p)
        trees = json.dumps([str(t) for t in tree_texts])
        with self._transaction() as c:
            c.execute(
                "INSERT OR REPLACE INTO segments (segment, t_start, t_end, f_real, trees, log_path) "
                "VALUES (?, ?, ?, ?, ?, ?)",
                (int(segment), float(t_start), float(t_end), _real(f_real), trees, rel),
            )

    FRESH_COLUMNS = ("individual_id", "tree", "source", "ea_fitness", "ea_n_evals", "n", "mean", "std",
                     "ci95", "seed", "start", "robots", "seconds", "profile")

    def record_fresh(self, rows: Iterable[dict[str, Any]]) -> int:
        """Record one fresh evaluation (``btlang.evolution.fresh``): one row per candidate with
        the keys of ``FRESH_COLUMNS``, in ONE transaction; returns its ``evaluation`` number
        (1, 2, ... per store; the newest is what ``fresh()`` returns)."""
        now = _now()
        with self._transaction() as c:
            number = c.execute("SELECT COALESCE(MAX(evaluation), 0) + 1 FROM fresh_evaluations").fetchone()[0]
            values = []
            for r in rows:
                values.append((
                    number, int(r["individual_id"]), str(r["tree"]), str(r["source"]),
                    _real(r.get("ea_fitness")),
                    None if r.get("ea_n_evals") is None else int(r["ea_n_evals"]), int(r["n"]),
                    _real(r["mean"]), _real(r["std"]), _real(r["ci95"]), int(r["seed"]), str(r["start"]),
                    int(r["robots"]), float(r["seconds"]), str(r["profile"]), now))
            c.executemany(
                "INSERT INTO fresh_evaluations (evaluation, " + ", ".join(self.FRESH_COLUMNS) + ", recorded) "
                "VALUES (" + ", ".join("?" * (len(self.FRESH_COLUMNS) + 2)) + ")", values)
            c.execute("UPDATE runs SET updated = ? WHERE id = 1", (now,))
        return int(number)

    def fresh(self, evaluation: int | None = None) -> list[dict[str, Any]]:
        """The rows of one fresh evaluation (default: the newest), best fresh mean first
        (ties: the order they were recorded in); [] if the run has none."""
        if evaluation is None:
            evaluation = self._rows("SELECT MAX(evaluation) FROM fresh_evaluations")[0][0]
            if evaluation is None:
                return []
        rows = self._rows("SELECT * FROM fresh_evaluations WHERE evaluation = ? "
                          "ORDER BY mean IS NULL, mean DESC, rowid", (int(evaluation),))
        return [dict(r) for r in rows]

    # ---- reading -------------------------------------------------------------------------

    def _rows(self, sql: str, params: tuple = ()) -> list[sqlite3.Row]:
        with self._lock:
            return self._conn.execute(sql, params).fetchall()

    def info(self) -> dict[str, Any]:
        run = self._rows("SELECT * FROM runs WHERE id = 1")[0]
        counts = {
            name: self._rows(f"SELECT COUNT(*) FROM {name}")[0][0]
            for name in ("islands", "generations", "individuals", "migrations", "segments",
                         "fresh_evaluations")
        }
        return {
            "directory": str(self.directory),
            "config": json.loads(run["config"]),
            "seed": run["seed"],
            "started": run["started"],
            "updated": run["updated"],
            "status": run["status"],
            "schema_version": SCHEMA_VERSION,
            **counts,
        }

    @property
    def config(self) -> dict:
        return json.loads(self._rows("SELECT config FROM runs WHERE id = 1")[0][0])

    def islands(self) -> list[dict[str, Any]]:
        return [dict(r) for r in self._rows("SELECT * FROM islands ORDER BY island")]

    def island_ids(self) -> list[int]:
        """Islands that are registered or have recorded a generation."""
        rows = self._rows("SELECT island FROM islands UNION SELECT island FROM generations ORDER BY 1")
        return [r[0] for r in rows]

    def last_generation(self, island: int) -> int | None:
        row = self._rows("SELECT MAX(generation) FROM generations WHERE island = ?", (int(island),))[0]
        return row[0]

    def generations(self, island: int | None = None) -> list[dict[str, Any]]:
        sql = "SELECT * FROM generations"
        params: tuple = ()
        if island is not None:
            sql += " WHERE island = ?"
            params = (int(island),)
        rows = self._rows(sql + " ORDER BY island, generation", params)
        out = []
        for r in rows:
            d = dict(r)
            d["stats"] = json.loads(d["stats"])
            out.append(d)
        return out

    def population(self, island: int, generation: int | None = None) -> list[dict[str, Any]]:
        """An island's population at ``generation`` (default: its last), in slot order:
        id, parents, operator, tree (text), born_generation, n_evals, mean, var."""
        if generation is None:
            generation = self.last_generation(island)
            if generation is None:
                return []
        rows = self._rows(
            "SELECT p.slot, p.individual_id AS id, i.parents, i.operator, i.tree, i.born_generation, "
            "i.island AS origin_island, p.n_evals, p.mean, p.var FROM population p "
            "JOIN individuals i ON i.id = p.individual_id "
            "WHERE p.island = ? AND p.generation = ? ORDER BY p.slot",
            (int(island), int(generation)),
        )
        return [dict(r, parents=json.loads(r["parents"])) for r in rows]

    def individual(self, ind_id: int) -> dict[str, Any] | None:
        rows = self._rows("SELECT * FROM individuals WHERE id = ?", (int(ind_id),))
        return dict(rows[0], parents=json.loads(rows[0]["parents"])) if rows else None

    def migrations(self, island: int | None = None) -> list[dict[str, Any]]:
        sql = "SELECT * FROM migrations"
        params: tuple = ()
        if island is not None:
            sql += " WHERE to_island = ?"
            params = (int(island),)
        return [dict(r) for r in self._rows(sql + " ORDER BY to_island, generation, rowid", params)]

    def segments(self) -> list[dict[str, Any]]:
        """Every real-swarm segment, validated: a damaged row is a StoreError naming it."""
        out = []
        for r in self._rows("SELECT * FROM segments ORDER BY segment"):
            try:
                trees = json.loads(r["trees"])
            except (TypeError, ValueError):
                trees = None
            f = r["f_real"]
            ok = (isinstance(trees, list) and all(isinstance(t, str) for t in trees)
                  and (f is None or (type(f) in (int, float) and math.isfinite(f)))
                  and all(type(r[k]) in (int, float) for k in ("t_start", "t_end")))
            if not ok:
                raise StoreError(f"{self.directory}: damaged run store: segment {r['segment']!r} is not "
                                 "a segment (trees, f_real or times of the wrong kind)")
            out.append(dict(r, trees=trees))
        return out

    def first_id_of_tree(self, tree: str) -> int | None:
        """The smallest id of an individual with this evolved tree text (the paper names a
        controller by its id), or None when no individual has it."""
        row = self._rows("SELECT MIN(id) FROM individuals WHERE tree = ?", (tree,))[0]
        return None if row[0] is None else int(row[0])

    def best(self, island: int | None = None, generation: int | None = None) -> dict[str, Any] | None:
        """The fittest recorded individual: the ``best_id`` of ``island`` at ``generation``
        (default: each island's last generation), the highest best_fitness across islands
        when ``island`` is None. Returns the individual's row plus island, generation,
        n_evals, mean, var; None if nothing matches."""
        where, params = [], []
        if island is not None:
            where.append("g.island = ?")
            params.append(int(island))
        if generation is not None:
            where.append("g.generation = ?")
            params.append(int(generation))
        else:
            where.append("g.generation = (SELECT MAX(generation) FROM generations h "
                         "WHERE h.island = g.island)")
        rows = self._rows(
            "SELECT g.island, g.generation, g.best_id AS id, g.best_fitness, i.tree, i.parents, i.operator, "
            "i.born_generation, p.n_evals, p.mean, p.var FROM generations g "
            "JOIN individuals i ON i.id = g.best_id "
            "LEFT JOIN population p ON p.island = g.island AND p.generation = g.generation "
            "AND p.individual_id = g.best_id "
            "WHERE " + " AND ".join(where) +
            " ORDER BY g.best_fitness IS NULL, g.best_fitness DESC, g.island LIMIT 1",
            tuple(params),
        )
        return dict(rows[0], parents=json.loads(rows[0]["parents"])) if rows else None

    def champions(self) -> list[dict[str, Any]]:
        """Every island's recorded best (``best_id``) at every generation, in generation then
        island order: island, generation, id, best_fitness, n_evals (of that generation), tree."""
        rows = self._rows(
            "SELECT g.island, g.generation, g.best_id AS id, g.best_fitness, p.n_evals, i.tree "
            "FROM generations g JOIN individuals i ON i.id = g.best_id "
            "LEFT JOIN population p ON p.island = g.island AND p.generation = g.generation "
            "AND p.individual_id = g.best_id ORDER BY g.generation, g.island")
        return [dict(r) for r in rows]

    def history(self) -> Iterator[dict[str, Any]]:
        """Every population entry joined with its individual, in island/generation/slot order.
        Streams from the database (a full run is hundreds of thousands of rows)."""
        cur = self._conn.execute(
            "SELECT p.island, p.generation, p.slot, p.individual_id, p.n_evals, p.mean, p.var, "
            "i.island AS origin_island, i.born_generation, i.operator, i.parents, i.tree "
            "FROM population p JOIN individuals i ON i.id = p.individual_id "
            "ORDER BY p.island, p.generation, p.slot"
        )
        for r in cur:
            yield dict(r)

    def all_individuals(self) -> Iterator[dict[str, Any]]:
        """Every individual once (id order), streamed."""
        for r in self._conn.execute("SELECT * FROM individuals ORDER BY id"):
            yield dict(r)

    def integrity_problems(self) -> list[str]:
        """Empty when the database is sound and every recorded generation is whole."""
        problems = [r[0] for r in self._rows("PRAGMA integrity_check") if r[0] != "ok"]
        for r in self._rows(
            "SELECT g.island, g.generation, g.pop_size, COUNT(p.slot) AS n FROM generations g "
            "LEFT JOIN population p ON p.island = g.island AND p.generation = g.generation "
            "GROUP BY g.island, g.generation HAVING n != g.pop_size"
        ):
            problems.append(f"island {r[0]} generation {r[1]}: {r[3]} of {r[2]} population rows")
        for r in self._rows(
            "SELECT p.island, p.generation, COUNT(*) FROM population p LEFT JOIN generations g "
            "ON g.island = p.island AND g.generation = p.generation WHERE g.island IS NULL "
            "GROUP BY p.island, p.generation"
        ):
            problems.append(f"island {r[0]} generation {r[1]}: population rows without a generation")
        return problems


class _Transaction:
    """``with store._transaction() as conn:`` -- BEGIN IMMEDIATE, COMMIT or ROLLBACK."""

    def __init__(self, conn: sqlite3.Connection | None, lock: threading.Lock):
        if conn is None:
            raise StoreError("the run store is closed")
        self.conn = conn
        self.lock = lock

    def __enter__(self) -> sqlite3.Connection:
        self.lock.acquire()
        try:
            self.conn.execute("BEGIN IMMEDIATE")
        except BaseException:
            self.lock.release()
            raise
        return self.conn

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        try:
            self.conn.execute("COMMIT" if exc_type is None else "ROLLBACK")
        finally:
            self.lock.release()

