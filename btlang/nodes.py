"""The node table: the one description of btlang's node kinds and registers.

Every stage reads this table: the parser (arity and argument types), the printer,
the reference interpreter, the reducer, the genetic operators and the code
generators. Adding a node is one entry here plus its semantics in each backend
(``btlang.interpreter``, ``btlang.codegen``); a test checks every backend covers
every entry.

Argument kinds (docs/language.md):

- ``C``  a child tree (``C+`` in a signature: one or more further children)
- ``W``  a writable vector register
- ``V``  any vector register
- ``X``  a writable vector component (``vgoal.x``, ``vgoal.y``, ``vscr.x``, ``vscr.y``)
- ``S``  any vector component (``REG.x`` or ``REG.y`` for every register)
- ``K``  a real constant
- ``A``  an angle in degrees
- ``P``  a probability in [0, 1]
- ``N``  an integer count
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

# Statuses, as small integers shared by every backend.
SUCCESS = 0
FAILURE = 1
RUNNING = 2
STATUS_NAMES = {SUCCESS: "S", FAILURE: "F", RUNNING: "R"}
STATUS_WORDS = {SUCCESS: "SUCCESS", FAILURE: "FAILURE", RUNNING: "RUNNING"}  # their names in generated code

COMPOSITE = "composite"
DECORATOR = "decorator"
ACTION = "action"
QUERY = "query"
CONSTANT = "constant"
GROUPS = (COMPOSITE, DECORATOR, ACTION, QUERY, CONSTANT)

# Parameter kinds and their legal ranges (inclusive). The parser rejects values
# outside them; the genetic operators draw from the narrower ``GENERATE_RANGES``.
PARAM_KINDS = ("K", "A", "P", "N")
PARAM_RANGES: dict[str, tuple[float, float]] = {
    "K": (-1000.0, 1000.0),
    "A": (-180.0, 180.0),
    "P": (0.0, 1.0),
    "N": (1, 9),
}
GENERATE_RANGES: dict[str, tuple[float, float]] = {
    "K": (-25.0, 25.0),
    "A": (-180.0, 180.0),
    "P": (0.0, 1.0),
    "N": (1, 9),
}
REGISTER_KINDS = ("W", "V")  # whole vector registers
COMPONENT_KINDS = ("X", "S")  # one component of a register: "vgoal.x", "vblue.y"


@dataclass(frozen=True)
class NodeKind:
    """One row of the node table."""

    name: str
    signature: tuple[str, ...]  # e.g. ("C", "C+") or ("W", "K", "A")
    group: str
    doc: str
    opcode: int
    stochastic: bool = False  # carries a randomness key (docs/language.md)
    memory: bool = False  # keeps per-robot memory across ticks
    stops_on: int | None = None  # composites: the child status that ends the tick early (seq F, sel S)
    reads_target: bool = False  # a write action that reads the register it writes (mulas)
    fixed_writes: tuple[str, ...] = ()  # registers written without a W argument (avoiding: vgoal)
    # Leaves: every status the node can return, whatever its arguments and sensors (the reducer's
    # status analysis relies on it); empty for composites and decorators.
    returns: tuple[int, ...] = ()

    @property
    def n_children_min(self) -> int:
        return sum(1 for a in self.signature if a in ("C", "C+"))

    @property
    def variadic(self) -> bool:
        return "C+" in self.signature

    @property
    def params(self) -> tuple[str, ...]:
        """The non-child argument kinds, in order."""
        return tuple(a for a in self.signature if a not in ("C", "C+"))

    @property
    def is_leaf(self) -> bool:
        return self.n_children_min == 0

    @property
    def writes(self) -> bool:
        """Writes a register (all of it, ``W``, or one component, ``X``)."""
        return "W" in self.signature or "X" in self.signature

    @cached_property  # the reference interpreter asks on every tick of a composite
    def stop_and_done(self) -> tuple[int, int]:
        """Composites: (the child status that ends the tick early, the status returned when every
        child let it go on): seq (F, S), sel (S, F)."""
        if self.stops_on is None:
            raise ValueError(f"{self.name} is not a composite")
        return self.stops_on, (SUCCESS if self.stops_on == FAILURE else FAILURE)

    def read_positions(self) -> tuple[int, ...]:
        """Argument positions this node reads registers or components from (kinds V and S)."""
        return tuple(i for i, k in enumerate(self.params) if k in ("V", "S"))


_ROWS: list[tuple[str, str, str, str, dict[str, object]]] = [
    ("seq", "C C+", COMPOSITE, "ticks children left to right; returns the first F or R, else S",
     {"stops_on": FAILURE}),
    ("sel", "C C+", COMPOSITE, "ticks children left to right; returns the first S or R, else F",
     {"stops_on": SUCCESS}),
    ("seqm", "C C+", COMPOSITE, "sequence with memory: resumes at the child that returned R",
     {"memory": True, "stops_on": FAILURE}),
    ("selm", "C C+", COMPOSITE, "selector with memory: resumes at the child that returned R",
     {"memory": True, "stops_on": SUCCESS}),
    ("invert", "C", DECORATOR, "S becomes F, F becomes S, R stays R", {}),
    ("successd", "C", DECORATOR, "F becomes S; S and R pass", {}),
    ("failured", "C", DECORATOR, "S becomes F; F and R pass", {}),
    ("repeat", "N C", DECORATOR, "F passes up and resets; S counts down; S at 0 (then resets), else R",
     {"memory": True}),
    ("movcv", "W K A", ACTION, "W := K*(cos A, sin A); S", {"returns": (SUCCESS,)}),
    ("movv", "W V", ACTION, "W := V; S", {"returns": (SUCCESS,)}),
    ("mulas", "W V K", ACTION, "W := W + K*V; S", {"reads_target": True, "returns": (SUCCESS,)}),
    ("rotav", "W V A", ACTION, "W := rot(A)*V; S", {"returns": (SUCCESS,)}),
    ("addv", "W V V", ACTION, "W := V1 + V2; S", {"returns": (SUCCESS,)}),
    ("maddc", "X S S K", ACTION, "X := S1 + K*S2 (one component; the other is untouched); S",
     {"returns": (SUCCESS,)}),
    ("ifanglt", "V A", QUERY, "S if V != 0 and angle(V) < A, else F", {"returns": (SUCCESS, FAILURE)}),
    ("iflenlt", "V K", QUERY, "S if |V| < K, else F", {"returns": (SUCCESS, FAILURE)}),
    ("ifprob", "V K", QUERY, "S with probability clamp(K*|V|, 0, 1), else F",
     {"stochastic": True, "returns": (SUCCESS, FAILURE)}),
    ("prob", "P", QUERY, "S with probability P, else F", {"stochastic": True, "returns": (SUCCESS, FAILURE)}),
    ("bfront", "", QUERY, "S if vblue is non-zero and points straight ahead, else F",
     {"returns": (SUCCESS, FAILURE)}),
    ("bleft", "", QUERY, "S if the left camera third sees blue, else F", {"returns": (SUCCESS, FAILURE)}),
    ("bright", "", QUERY, "S if the right camera third sees blue, else F", {"returns": (SUCCESS, FAILURE)}),
    ("avoiding", "", ACTION, "if an IR reading exceeds the threshold: vgoal := -vprox and R; else F",
     {"fixed_writes": ("vgoal",), "returns": (RUNNING, FAILURE)}),
    ("success", "", CONSTANT, "always S", {"returns": (SUCCESS,)}),
    ("failure", "", CONSTANT, "always F", {"returns": (FAILURE,)}),
    ("running", "", CONSTANT, "always R", {"returns": (RUNNING,)}),
]

NODES: dict[str, NodeKind] = {}
for _i, (_name, _sig, _group, _doc, _flags) in enumerate(_ROWS):
    NODES[_name] = NodeKind(
        name=_name,
        signature=tuple(_sig.split()),
        group=_group,
        doc=_doc,
        opcode=_i,
        **_flags,  # type: ignore[arg-type]
    )
NODES_BY_OPCODE: tuple[NodeKind, ...] = tuple(NODES.values())


@dataclass(frozen=True)
class Register:
    """One blackboard register (robot frame: x forward, y to the left)."""

    name: str
    index: int
    writable: bool
    doc: str
    value: tuple[float, float] | None = None  # the fixed value of a constant register

    @property
    def constant(self) -> bool:
        return self.value is not None


# Constant registers: read-only, never refreshed, the same on every backend.
_CONSTANTS: dict[str, tuple[float, float]] = {"vzero": (0.0, 0.0), "vfwd": (1.0, 0.0)}
_REGS = [
    ("vgoal", True, "the direction the robot should move in; read by the motor law after each tick"),
    ("vscr", True, "scratch vector"),
    ("vblue", False, "unit vector toward the mean centre angle of the camera thirds seeing blue"),
    ("vup", False, "world +x in the robot frame: (cos theta, -sin theta)"),
    ("vattr", False, "sum of unit bearing vectors to neighbours in range-and-bearing range"),
    ("vprox", False, "sum of P_i*(cos q_i, sin q_i) over the IR sensors"),
    ("vzero", False, "(0, 0)"),
    ("vfwd", False, "(1, 0): straight ahead"),
]
REGISTERS: dict[str, Register] = {
    n: Register(n, i, w, d, _CONSTANTS.get(n)) for i, (n, w, d) in enumerate(_REGS)
}
REGISTERS_BY_INDEX: tuple[Register, ...] = tuple(REGISTERS.values())
WRITABLE = tuple(r.name for r in REGISTERS.values() if r.writable)
READABLE = tuple(REGISTERS)
CONSTANT_REGISTERS = tuple(r.name for r in REGISTERS.values() if r.constant)
SENSOR_REGISTERS = tuple(r.name for r in REGISTERS.values() if not r.writable and not r.constant)
N_REGISTERS = len(REGISTERS)

# Vector components (kinds X and S): ``REG.x`` / ``REG.y``, component index 0 / 1.
COMPONENTS = ("x", "y")
WRITABLE_COMPONENTS = tuple(f"{r}.{c}" for r in WRITABLE for c in COMPONENTS)
READABLE_COMPONENTS = tuple(f"{r}.{c}" for r in READABLE for c in COMPONENTS)
# Components of constant registers that are exactly zero (vzero.x, vzero.y, vfwd.y).
ZERO_COMPONENTS = tuple(
    f"{r}.{c}" for r, v in _CONSTANTS.items() for c, x in zip(COMPONENTS, v, strict=True) if x == 0.0
)


def split_component(name: str) -> tuple[str, int]:
    """``"vgoal.y"`` -> ``("vgoal", 1)``; a ValueError for anything else."""
    reg, dot, comp = name.partition(".")
    if not dot or reg not in REGISTERS or comp not in COMPONENTS:
        raise ValueError(f"not a vector component: {name!r}")
    return reg, COMPONENTS.index(comp)


def component(register: str, index: int) -> str:
    """``("vgoal", 1)`` -> ``"vgoal.y"``."""
    return f"{register}.{COMPONENTS[index]}"


def components_of(register: str) -> tuple[str, str]:
    return component(register, 0), component(register, 1)


def kind(name: str) -> NodeKind:
    return NODES[name]


def param_in_range(kind_code: str, value: float) -> bool:
    lo, hi = PARAM_RANGES[kind_code]
    if not math.isfinite(value):
        return False
    if kind_code == "N" and value != int(value):
        return False
    return lo <= value <= hi


def nodes_in_group(group: str) -> tuple[NodeKind, ...]:
    return tuple(k for k in NODES.values() if k.group == group)
