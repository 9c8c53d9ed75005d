"""One member of an island's population: its tree, heritage and fitness statistics.

An individual is identified by an id unique across islands (``island * 10**9 + serial``),
remembers its parents' ids and the operator that made it (``init``, ``crossover``,
``random``, ``migrant``, plus applied mutations such as ``crossover+mutparam``), and keeps
a running mean and sample variance of its fitness (Welford) over every evaluation it got.
Unchanged individuals keep their id and statistics from one generation to the next.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

from btlang.ast import Node
from btlang.parser import parse, to_text

ID_STRIDE = 10**9  # id = island * ID_STRIDE + serial
ONE_LINE = 10**9  # printer width that keeps a tree on one line
TEXT_CACHE = 1 << 15  # migrant texts whose parsed tree is kept (a few generations of nine islands)


def make_id(island: int, serial: int) -> int:
    return island * ID_STRIDE + serial


def island_of(individual_id: int) -> int:
    return individual_id // ID_STRIDE


def tree_text(tree: Node) -> str:
    """The canonical one-line text of a tree (what checkpoints, migrants and the store keep).
    An individual's tree is printed every generation by the store, the checkpoint and
    migration: the printer caches one-line texts by node identity, so this is a lookup.
    (Not an ``lru_cache``: equal trees may print differently, ``0`` and ``-0``.)"""
    return to_text(tree, width=ONE_LINE)


@lru_cache(maxsize=TEXT_CACHE)
def parse_tree_text(text: str, origin: str) -> Node:
    """``parse(text, origin)``, cached: the same migrant tree arrives generation after
    generation, and a parsed tree is an immutable value. Errors are not cached."""
    return parse(text, origin)


def lower_confidence(n_evals: int, mean: float | None, var: float | None, z: float = 1.96) -> float:
    """The modified tournament's fitness from evaluation statistics: mean - z*sqrt(var/n), or
    half the fitness after a single evaluation (paper section 3.6; for a negative fitness the
    same penalty, mean - |mean|/2, so one evaluation never looks better than it was); -inf if
    never evaluated."""
    if not n_evals or mean is None:
        return -math.inf
    if n_evals == 1:
        return mean - 0.5 * abs(mean)  # half the fitness (a penalty also when negative)
    return mean - z * math.sqrt(max(var or 0.0, 0.0) / n_evals)


@dataclass
class Individual:
    id: int
    parents: tuple[int, ...]
    operator: str
    tree: Node  # the evolved part, without the (sel avoiding ...) prefix
    n_evals: int = 0
    mean: float = 0.0
    var: float = 0.0  # sample variance (n - 1 denominator); 0 with fewer than two evaluations
    born: int | None = None  # the generation of the island in which it was made

    def add_evaluation(self, fitness: float) -> None:
        """Welford's update of the running mean and sample variance."""
        f = float(fitness)
        n = self.n_evals + 1
        m2 = self.var * (self.n_evals - 1) if self.n_evals > 1 else 0.0
        delta = f - self.mean
        mean = self.mean + delta / n
        m2 += delta * (f - mean)
        self.n_evals, self.mean = n, mean
        self.var = m2 / (n - 1) if n > 1 else 0.0

    def lower_confidence(self, z: float = 1.96) -> float:
        """The modified tournament's fitness (``lower_confidence``)."""
        return lower_confidence(self.n_evals, self.mean, self.var, z)

    @property
    def lcb95(self) -> float:
        return self.lower_confidence(1.96)

    @property
    def origin(self) -> int:
        """The id this individual descends from unchanged: its source for a migrant, else itself."""
        return self.parents[0] if self.operator == "migrant" and self.parents else self.id

    def to_json(self) -> dict:
        return {"id": self.id, "parents": list(self.parents), "operator": self.operator,
                "tree": tree_text(self.tree), "n_evals": self.n_evals, "mean": self.mean, "var": self.var,
                "born": self.born}

    @classmethod
    def from_json(cls, data: dict) -> Individual:
        """The individual of a checkpoint entry, its statistics checked (a ValueError says what
        is wrong: counts are non-negative integers, mean and variance finite, variance >= 0)."""
        ident, parents, born = data["id"], data["parents"], data.get("born")
        if type(ident) is not int or not 0 <= ident < 2**63:
            raise ValueError(f"individual id {ident!r:.30}")
        if not isinstance(parents, list) or any(type(p) is not int or not 0 <= p < 2**63 for p in parents):
            raise ValueError(f"individual {ident}: parents {parents!r:.40}")
        if born is not None and (type(born) is not int or born < 0):
            raise ValueError(f"individual {ident}: born {born!r:.20}")
        ind = cls(ident, tuple(parents), str(data["operator"]), parse(data["tree"], "<checkpoint>"),
                  data["n_evals"], float(data["mean"]), float(data["var"]), born)
        if type(ind.n_evals) is not int or ind.n_evals < 0:
            raise ValueError(f"individual {ind.id}: n_evals {ind.n_evals!r:.20}")
        if not (math.isfinite(ind.mean) and math.isfinite(ind.var) and ind.var >= 0):
            raise ValueError(f"individual {ind.id}: mean {ind.mean!r}, var {ind.var!r}")
        return ind
