"""Trees as values: read, print, measure, reduce, compare and explain them (``btlang.parse``,
``load``, ``to_text``, ``outline``, ``to_dot``, ``tree_stats``, ``reduce``, ``equivalent``,
``explain``; docs/api.md).

Each function does what a ``btc`` subcommand does (``check``/``fmt``, ``show``, ``check``,
``reduce``, ``equiv``, ``explain``) and returns values instead of printing. Bad input is a
``BtlangError``: ``ParseError`` (``FILE:LINE:COL: error: MESSAGE``) for bad tree text,
``UsageError`` for an argument of the wrong kind or out of range.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from btlang.api import arguments as check
from btlang.ast import Node, node_count
from btlang.ast import depth as depth_of
from btlang.errors import BtlangError, ParseError, UsageError
from btlang.parser import parse as _parse
from btlang.parser import parse_file as _parse_file
from btlang.parser import to_text as _to_text
from btlang.parser.outline import dot_lines, outline_lines
from btlang.parser.printer import WIDTH

if TYPE_CHECKING:
    from btlang.explainer.law import Law
    from runtime.config import SimConfig

__all__ = ["BtlangError", "Equivalence", "Explanation", "Node", "ParseError", "Reduced", "TreeStats",
           "UsageError", "equivalent", "explain", "load", "outline", "parse", "reduce", "to_dot", "to_text",
           "tree_stats"]

STEP_LIMIT = 10_000  # btlang.reducer.DEFAULT_STEP_LIMIT (not imported here: the reducer loads numpy)


def parse(text: str | bytes, filename: str = "<input>") -> Node:
    """The tree in ``text`` (btlang source: defines, then one root tree; defines are expanded).

    ``filename`` names the text in error messages. Raises ``ParseError`` for bad text, whose
    ``str()`` is ``FILENAME:LINE:COL: error: MESSAGE`` and whose ``line`` and ``column``
    attributes say where.

    >>> to_text(parse("(seq bfront (movcv vgoal 1 0))"))
    '(seq bfront (movcv vgoal 1 0))'
    """
    if not isinstance(text, (str, bytes)):
        raise UsageError(f"text must be btlang source (str or bytes), got {type(text).__name__}")
    return _parse(text, str(filename))


def load(path: str | os.PathLike[str]) -> Node:
    """The tree in the ``.bt`` file at ``path``, read as every ``btc`` command reads a file.

    Raises ``ParseError`` (``PATH:LINE:COL: error: MESSAGE``) for bad text and ``BtlangError``
    (``PATH: error: cannot read file: ...``) for a file that is missing or unreadable."""
    return _parse_file(check.path("path", path)).root


def to_text(tree: Node, width: int = WIDTH) -> str:
    """The canonical text of ``tree`` (what ``btc fmt`` prints), lines at most ``width``
    characters where the tree allows; ``parse(to_text(t)) == t`` for every tree ``t``."""
    return _to_text(check.tree("tree", tree), check.whole("width", width))


def outline(tree: Node) -> str:
    """``tree`` as ``btc show`` prints it: a numbered outline like the paper's Figure 2, one node
    per line (its parameters after it, children indented two spaces under their parent); line N is
    the node with preorder index N-1 (``Tick.acting``, trajectory logs, ``coverage``). No final
    newline: ``print(outline(tree))`` prints what ``btc show`` does."""
    return "\n".join(outline_lines(check.tree("tree", tree)))


def to_dot(tree: Node) -> str:
    """``tree`` as a Graphviz digraph (``btc show --format dot``), node ``nI`` the node with
    preorder index I, coloured by node group; ``dot -Tsvg`` draws it. No final newline, as
    ``outline``."""
    return "\n".join(dot_lines(check.tree("tree", tree)))


@dataclass(frozen=True)
class TreeStats:
    """What ``tree_stats`` returns: ``nodes`` (every node, defines expanded: what a robot runs) and
    ``depth`` (a leaf alone is depth 1). ``str()``: ``N nodes, depth D``, as ``btc check`` says."""

    nodes: int
    depth: int

    def __str__(self) -> str:
        return f"{self.nodes} nodes, depth {self.depth}"


def tree_stats(tree: Node) -> TreeStats:
    """``tree``'s node count and depth, the figures ``btc check`` prints for a good file
    (``FILE: ok, N nodes, depth D``)."""
    check.tree("tree", tree)
    return TreeStats(node_count(tree), depth_of(tree))


@dataclass(frozen=True)
class Reduced:
    """What ``reduce`` returns: the reduced tree and how it was reached.

    ``laws`` holds ``(law name, times it fired)``, most frequent first (ties by name), as
    ``btc reduce --explain`` lists them; ``docs/reducer.md`` states every law."""

    tree: Node
    original: Node
    laws: tuple[tuple[str, int], ...]
    steps: int
    hit_limit: bool
    explanation: tuple[str, ...] = field(repr=False)  # the ``; ...`` lines of ``btc reduce --explain``

    @property
    def nodes_before(self) -> int:
        return node_count(self.original)

    @property
    def nodes_after(self) -> int:
        return node_count(self.tree)


def reduce(tree: Node, *, evolved: bool = False, step_limit: int = STEP_LIMIT) -> Reduced:
    """``tree`` simplified by the reducer's identity laws to a fixed point (``btc reduce``).

    The tree is taken as the robot runs it. ``evolved=True``: it is only the evolved part; it is
    reduced under the fixed prefix ``(sel avoiding TREE)`` and returned without the prefix when
    the prefix survives (``btc reduce --evolved``). Stops after ``step_limit`` rewrites
    (``hit_limit`` then says so). The result behaves exactly as the original
    (``equivalent`` checks that in simulation)."""
    from btlang.ast import strip_prefix, with_prefix
    from btlang.reducer import reduce_tree
    from btlang.reducer.report import explain as explain_lines

    check.tree("tree", tree)
    full = with_prefix(tree) if evolved else tree
    r = reduce_tree(full, step_limit=check.whole("step_limit", step_limit, low=0))
    out = r.tree
    if evolved:
        out = strip_prefix(out) or out
    laws = tuple(sorted(r.fired.items(), key=lambda kv: (-kv[1], kv[0])))
    return Reduced(out, tree, laws, r.steps, r.hit_limit, tuple(explain_lines(r)))


@dataclass(frozen=True)
class Equivalence:
    """What ``equivalent`` returns; true (``bool()``) when the trees behaved identically.

    ``str()`` is what ``btc equiv`` prints: ``equivalent over K seeds`` or the first divergence
    (``diverged: seed S, tick T, robot R, QUANTITY: A vs B``)."""

    equivalent: bool
    seeds: tuple[int, ...]
    divergence: str | None = None

    def __bool__(self) -> bool:
        return self.equivalent

    def __str__(self) -> str:
        return self.divergence or f"equivalent over {len(self.seeds)} seeds"


def equivalent(a: Node, b: Node, config: SimConfig | None = None, *, seeds: int | Sequence[int] = 5,
               backend: str = "bytecode", status: bool = False) -> Equivalence:
    """Whether trees ``a`` and ``b`` behave identically (``btc equiv``): both are simulated in
    ``config``'s world (default ``SimConfig()``: nine robots, 60 s) with the same seeds (``seeds``:
    a count K for seeds 0..K-1, or the seeds themselves), and their trajectory logs are compared
    tick by tick: poses, every sensor input and wheel output (and with ``status`` the root
    status of every robot). Each tree runs as given (an evolved tree needs its prefix)."""
    from btlang.reducer import equiv
    from runtime.api import trajectory_logger

    check.tree("a", a)
    check.tree("b", b)
    world = check.world(config)
    if isinstance(seeds, int) and not isinstance(seeds, bool):
        chosen = tuple(range(check.whole("seeds", seeds)))
    elif isinstance(seeds, Sequence) and seeds and all(type(s) is int for s in seeds):
        chosen = tuple(check.whole("each seed", s, low=0) for s in seeds)
    else:
        raise UsageError(f"seeds must be a count or a list of whole numbers, got {seeds!r:.40}")
    quantities = equiv.QUANTITIES + (equiv.OPTIONAL_QUANTITIES if status else ())
    d = equiv.compare_trees(a, b, chosen, trajectory_logger(world, backend), quantities)
    return Equivalence(d is None, chosen, None if d is None else d.describe())


@dataclass(frozen=True)
class Explanation:
    """What ``explain`` returns: a tree stated as a piecewise control law (docs/explain.md).

    ``text`` is what ``btc explain`` prints, ``data`` what ``btc explain --json`` prints;
    ``law`` is the law itself (``btlang.explainer.law.Law``: behaviours, conditions, parameters)."""

    law: Law
    filename: str
    text: str
    data: dict[str, Any] = field(compare=False, repr=False)

    def check(self, histories: int = 100, ticks: int = 20, seed: int = 0) -> str | None:
        """Confirm the law against the reference interpreter on ``histories`` random sensor
        histories of ``ticks`` ticks (``btc explain --check``): None when it matches at every
        tick, else the first counterexample in words."""
        from btlang.explainer.check import SensorModel, check_law
        from runtime.config import RobotModel
        from runtime.world import blue_table

        robot = RobotModel()
        xs, ys = blue_table(robot.camera_third_centres)
        model = SensorModel(tuple(robot.ir_angles), tuple(zip(xs, ys, strict=True)))
        result = check_law(self.law, check.whole("histories", histories), check.whole("ticks", ticks),
                           check.seed("seed", seed), model)
        c = result.counterexample
        if c is None:
            return None
        return (f"counterexample: history {c.history}, tick {c.tick}: {c.what}: the interpreter gives "
                f"{c.interpreter}, the law {c.law}")


def explain(tree: Node | str | os.PathLike[str]) -> Explanation:
    """``tree`` (a tree, or the path of a ``.bt`` file) reduced and stated as a piecewise control
    law (``btc explain``). From a file, ``LETTER = NUMBER`` pairs in its comments name the
    parameters. Raises ``BtlangError`` (``btlang.explainer.law.NotExact``) for a tree whose law cannot
    be stated exactly."""
    from btlang.explainer import comment_names, explain_tree, law_json, law_lines
    from btlang.parser.parser import decode, display_name, parse_program, read_source

    if isinstance(tree, Node):
        name, root, names = "<tree>", tree, {}
    else:
        if not isinstance(tree, (str, os.PathLike)):
            raise UsageError(f"tree must be a tree or the path of a .bt file, got {type(tree).__name__}")
        path = os.fspath(tree)
        name = display_name(path)
        source = decode(read_source(path), name)
        root, names = parse_program(source, name).root, comment_names(source)
    law = explain_tree(root, names)
    return Explanation(law, name, "\n".join(law_lines(law, name)), law_json(law, name))
