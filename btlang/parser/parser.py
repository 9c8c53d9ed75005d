"""Recursive-descent parser: tokens to an immutable ``Node`` tree.

Arguments are typed by the node table (``btlang.nodes``): a ``C`` takes a tree,
``W``/``V`` a register name, ``X``/``S`` a register component (``vgoal.x``),
``K``/``A``/``P``/``N`` a number in range. Defines
are expanded where they are used; the file's defines are kept in the returned
``Program`` so a library can be printed back. Probabilistic nodes without an
explicit ``:key`` get keys when they are read: first those in defines (in file
order, so every use of a define shares its node's key and a library prints back
with its defines), then those in the root, each the smallest positive key not
written anywhere in the file and not yet given, in preorder.
"""

from __future__ import annotations

import difflib
import math
import sys
from collections.abc import Iterable
from typing import BinaryIO

from btlang.ast import Node, Program, node_count
from btlang.errors import BtlangError, ParseError
from btlang.nodes import (
    COMPONENT_KINDS,
    COMPONENTS,
    NODES,
    PARAM_RANGES,
    READABLE_COMPONENTS,
    REGISTERS,
    WRITABLE,
    WRITABLE_COMPONENTS,
    NodeKind,
)
from btlang.parser.tokenizer import EOF, KEYWORD, LPAREN, NAME, NUMBER, RPAREN, Token, tokenize

_KIND_WORDS = {
    "W": "a writable register",
    "V": "a register",
    "X": "a writable component",
    "S": "a component",
    "K": "a number",
    "A": "an angle in degrees",
    "P": "a probability",
    "N": "an integer count",
}
_NON_FINITE_WORDS = ("inf", "infinity", "nan")
# Deeper nesting is refused with a message (the passes recurse, one Python frame per level).
MAX_NESTING = 200
# A tree may not grow beyond this many nodes once its defines are expanded: chained defines
# can double a tree at every define (40 of them in about 1 KB of text), and every pass over
# the expanded tree would take exponential time. Far above what any simulator holds.
MAX_TREE_NODES = 100_000
# Files are read up to this size, so that a device or a huge file fails with a message.
MAX_SOURCE_BYTES = 8 * 1024 * 1024


class _Parser:
    def __init__(self, source: str, filename: str):
        self.source = source
        self.filename = filename
        self.tokens = tokenize(source, filename)
        self.i = 0
        self.defines: dict[str, Node] = {}
        self.define_depths: dict[str, int] = {}
        self.define_order: list[str] = []
        self.open_parens: list[int] = []
        self.later_defines = self._scan_defines()
        self.used_keys = self._scan_keys()
        self.next_key = 1

    def _scan_keys(self) -> set[int]:
        """Every key written as ``:key N`` in the file (bad ones are reported later)."""
        toks = self.tokens
        keys = set()
        for j in range(len(toks) - 1):
            if toks[j].type == KEYWORD and toks[j].text == ":key" and toks[j + 1].type == NUMBER:
                x = float(toks[j + 1].text)
                if math.isfinite(x) and x == int(x):
                    keys.add(int(x))
        return keys

    def assign_keys(self, tree: Node) -> Node:
        """Give each probabilistic node without a key the next fresh key, in preorder."""
        args = tuple(self.assign_keys(a) if isinstance(a, Node) else a for a in tree.args)
        key = tree.key
        if key is None and tree.kind.stochastic:
            while self.next_key in self.used_keys:
                self.next_key += 1
            key = self.next_key
            self.used_keys.add(key)
        if key == tree.key and args == tree.args:
            return tree
        return Node(tree.op, args, key)

    def _scan_defines(self) -> dict[str, int]:
        """Where each top-level ``(define NAME`` names NAME, to explain a use before it."""
        found: dict[str, int] = {}
        toks = self.tokens
        for j in range(len(toks) - 2):
            if toks[j].type == LPAREN and toks[j + 1].type == NAME and toks[j + 1].text == "define":
                if toks[j + 2].type == NAME:
                    found.setdefault(toks[j + 2].text, toks[j + 2].pos)
        return found

    # -- helpers -----------------------------------------------------------
    def error(self, message: str, pos: int) -> ParseError:
        return ParseError(message, self.source, pos, self.filename)

    def peek(self) -> Token:
        return self.tokens[self.i]

    def next(self) -> Token:
        t = self.tokens[self.i]
        self.i += 1
        return t

    def where(self, pos: int) -> str:
        e = self.error("", pos)
        return f"{e.line}:{e.column}"

    def expect_close(self, what: str) -> Token:
        t = self.peek()
        if t.type == RPAREN:
            self.open_parens.pop()
            return self.next()
        if t.type == EOF:
            opened = self.open_parens[-1]
            raise self.error(f"expected ')' to close '(' at {self.where(opened)}, found end of file", t.pos)
        raise self.error(f"expected ')' after {what}, found {t.describe()}", t.pos)

    # -- grammar -----------------------------------------------------------
    def parse_file(self) -> Program:
        root: Node | None = None
        while True:
            t = self.peek()
            if t.type == EOF:
                break
            if t.type == RPAREN:
                raise self.error("unexpected ')' with no matching '('", t.pos)
            if self.is_define():
                if root is not None:
                    raise self.error("defines must come before the root tree", t.pos)
                self.parse_define()
                continue
            if root is not None:
                raise self.error(
                    f"expected end of file after the root tree, found {t.describe()} "
                    "(a file holds exactly one root tree)",
                    t.pos,
                )
            root = self.parse_tree()
        if root is None:
            t = self.peek()
            what = "only defines" if self.defines else "an empty file"
            raise self.error(f"expected a root tree, found {what}", t.pos)
        defines = tuple((n, self.defines[n]) for n in self.define_order)
        return Program(defines, self.assign_keys(root))

    def is_define(self) -> bool:
        t = self.peek()
        nxt = self.tokens[self.i + 1] if self.i + 1 < len(self.tokens) else None
        return t.type == LPAREN and nxt is not None and nxt.type == NAME and nxt.text == "define"

    def parse_define(self) -> None:
        open_tok = self.next()
        self.open_parens.append(open_tok.pos)
        self.next()  # 'define'
        name_tok = self.next()
        if name_tok.type != NAME:
            raise self.error(f"expected a name after 'define', found {name_tok.describe()}", name_tok.pos)
        name = name_tok.text
        if name in NODES or name == "define":
            what = "the keyword 'define'" if name == "define" else "a node name"
            raise self.error(f"cannot define '{name}': it is {what}", name_tok.pos)
        if name in REGISTERS:
            raise self.error(f"cannot define '{name}': it is a register name", name_tok.pos)
        if name in READABLE_COMPONENTS:
            raise self.error(f"cannot define '{name}': it is a register component", name_tok.pos)
        if name in self.defines:
            raise self.error(f"'{name}' is already defined", name_tok.pos)
        self.current_define = name
        if self.peek().type == RPAREN:
            raise self.error(f"expected a tree for define '{name}', found ')'", self.peek().pos)
        body = self.parse_tree()
        self.current_define = None
        self.expect_close(f"the body of define '{name}'")
        self.defines[name] = self.assign_keys(body)
        self.define_depths[name] = _depth(body)
        self.define_order.append(name)

    current_define: str | None = None

    def parse_tree(self) -> Node:
        t = self.next()
        if t.type == NAME:
            return self.named_tree(t, ())
        if t.type == LPAREN:
            self.open_parens.append(t.pos)
            head = self.next()
            if head.type != NAME:
                if head.type == EOF:
                    raise self.error(
                        f"expected ')' to close '(' at {self.where(t.pos)}, found end of file", head.pos
                    )
                raise self.error(f"expected a node name after '(', found {head.describe()}", head.pos)
            if head.text == "define":
                raise self.error("'define' is only allowed at the top level, before the root tree", head.pos)
            if head.text in NODES:
                return self.node_body(head)
            ref = self.named_tree(head, ())
            self.expect_close(f"'{head.text}' (a define takes no arguments)")
            return ref
        if t.type == EOF:
            raise self.error("expected a tree, found end of file", t.pos)
        if t.type == RPAREN:
            raise self.error("expected a tree, found ')'", t.pos)
        raise self.error(f"expected a tree, found {t.describe()}", t.pos)

    def named_tree(self, t: Token, _args: tuple) -> Node:
        name = t.text
        if name in NODES:
            kind = NODES[name]
            if kind.signature:
                raise self.error(
                    f"'{name}' needs arguments ({' '.join(kind.signature)}): write ({name} ...)", t.pos
                )
            return Node(name)
        if name == self.current_define:
            raise self.error(f"recursive define: '{name}' uses itself", t.pos)
        if name in self.defines:
            if len(self.open_parens) + self.define_depths[name] > MAX_NESTING:
                raise self.error(
                    f"using '{name}' here nests the tree deeper than {MAX_NESTING} levels, "
                    "which is not supported",
                    t.pos,
                )
            return self.defines[name]
        if name in REGISTERS:
            raise self.error(f"expected a tree, found register '{name}'", t.pos)
        if name in READABLE_COMPONENTS:
            raise self.error(f"expected a tree, found component '{name}'", t.pos)
        if name in self.later_defines:
            raise self.error(
                f"'{name}' is used before its define at {self.where(self.later_defines[name])} "
                "(a define may only use earlier defines)",
                t.pos,
            )
        hint = _did_you_mean(name, [*NODES, *self.defines])
        raise self.error(f"unknown node or define '{name}'{hint}", t.pos)

    def child_tree(self) -> Node:
        """A child of the node whose '(' is open: the tree grows one level. Depth counts tree
        levels, so ``success`` and ``(success)`` are as deep as each other."""
        if len(self.open_parens) >= MAX_NESTING:
            raise self.error(f"trees nested deeper than {MAX_NESTING} levels are not supported",
                             self.peek().pos)
        return self.parse_tree()

    def node_body(self, head: Token) -> Node:
        opened = self.open_parens[-1]
        kind = NODES[head.text]
        name = kind.name
        args: list = []
        pos = 0  # argument number, 1-based in messages
        for spec in kind.signature:
            if spec == "C+":
                while self.peek().type not in (RPAREN, EOF, KEYWORD):
                    args.append(self.child_tree())
                continue
            pos += 1
            t = self.peek()
            if t.type in (RPAREN, EOF, KEYWORD):
                if t.type == EOF:
                    self.expect_close(f"the arguments of '{name}'")
                n_found = len(args)
                raise self.error(
                    f"'{name}' expects {_arity_words(kind.signature)}, found {n_found}",
                    t.pos,
                )
            if spec == "C":
                args.append(self.child_tree())
            elif spec in ("W", "V"):
                args.append(self.register_arg(name, pos, spec))
            elif spec in COMPONENT_KINDS:
                args.append(self.component_arg(name, pos, spec))
            else:
                args.append(self.number_arg(name, pos, spec))
        n_children = sum(1 for a in args if isinstance(a, Node))
        if self.peek().type == EOF:  # the file ended inside this node: that is the error to report
            self.expect_close(f"the arguments of '{name}'")
        if kind.variadic and n_children < kind.n_children_min:
            raise self.error(
                f"'{name}' needs at least {kind.n_children_min} children, found {n_children}",
                self.peek().pos,
            )
        key = self.parse_keywords(kind)
        t = self.peek()
        if t.type not in (RPAREN, EOF):
            if not kind.signature:
                raise self.error(f"'{name}' takes no arguments, found {_found(t)}", t.pos)
            raise self.error(
                f"too many arguments to '{name}': it takes {_arity_words(kind.signature)}, "
                f"found an extra {_found(t)}",
                t.pos,
            )
        self.expect_close(f"the arguments of '{name}'")
        node = Node(name, tuple(args), key)
        if node_count(node) > MAX_TREE_NODES:
            raise self.error(
                f"this '{name}' has {node_count(node)} nodes with its defines expanded; "
                f"at most {MAX_TREE_NODES} are supported",
                opened,
            )
        return node

    def parse_keywords(self, kind: NodeKind) -> int | None:
        key = None
        while self.peek().type == KEYWORD:
            kw = self.next()
            if kw.text != ":key":
                raise self.error(f"unknown keyword '{kw.text}' (the only keyword is ':key')", kw.pos)
            if not kind.stochastic:
                raise self.error(
                    f"':key' is only for probabilistic nodes (prob, ifprob), not '{kind.name}'", kw.pos
                )
            if key is not None:
                raise self.error("':key' given twice", kw.pos)
            v = self.next()
            if v.type != NUMBER:
                raise self.error(f"expected a positive integer after ':key', found {v.describe()}", v.pos)
            x = float(v.text)
            if not (math.isfinite(x) and x == int(x) and 1 <= x < 2**31):
                raise self.error(f"':key' must be a positive integer below 2^31, found {v.text}", v.pos)
            key = int(x)
        return key

    def register_arg(self, node: str, pos: int, spec: str) -> str:
        t = self.next()
        choices = WRITABLE if spec == "W" else tuple(REGISTERS)
        want = ("a writable register" if spec == "W" else "a register") + " (" + ", ".join(choices) + ")"
        where = f"argument {pos} of '{node}' must be {want}"
        if t.type == NAME:
            if t.text in REGISTERS:
                if spec == "W" and not REGISTERS[t.text].writable:
                    raise self.error(f"{where}, found read-only register '{t.text}'", t.pos)
                return t.text
            if t.text in READABLE_COMPONENTS:
                raise self.error(
                    f"{where}, found component '{t.text}' (this argument takes a whole register)", t.pos
                )
            if t.text in NODES or t.text in self.defines:
                what = "node" if t.text in NODES else "define"
                raise self.error(f"{where}, found {what} '{t.text}'", t.pos)
            raise self.error(
                f"{where}, found unknown register '{t.text}'{_did_you_mean(t.text, choices)}", t.pos
            )
        if t.type == LPAREN:
            raise self.error(f"{where}, found a tree", t.pos)
        raise self.error(f"{where}, found {t.describe()}", t.pos)

    def component_arg(self, node: str, pos: int, spec: str) -> str:
        """A register component ``REG.x`` / ``REG.y``: writable ones only for ``X``."""
        t = self.next()
        if spec == "X":
            want = "a writable component (" + ", ".join(WRITABLE_COMPONENTS) + ")"
        else:
            want = "a component (REG.x or REG.y, REG one of " + ", ".join(REGISTERS) + ")"
        where = f"argument {pos} of '{node}' must be {want}"
        if t.type != NAME:
            raise self.error(f"{where}, found {_found(t)}", t.pos)
        text = t.text
        reg, dot, comp = text.partition(".")
        if not dot:
            if text in REGISTERS:
                if spec == "X" and not REGISTERS[text].writable:
                    raise self.error(f"{where}, found read-only register '{text}'", t.pos)
                raise self.error(
                    f"{where}, found register '{text}' (write '{text}.x' or '{text}.y' for one component)",
                    t.pos,
                )
            if text in NODES or text in self.defines:
                what = "node" if text in NODES else "define"
                raise self.error(f"{where}, found {what} '{text}'", t.pos)
            hint = _did_you_mean(text, READABLE_COMPONENTS)
            raise self.error(f"{where}, found unknown component '{text}'{hint}", t.pos)
        if reg not in REGISTERS:
            raise self.error(
                f"{where}, found '{text}', a component of unknown register '{reg}'"
                f"{_did_you_mean(reg, REGISTERS)}",
                t.pos,
            )
        if comp not in COMPONENTS:
            raise self.error(
                f"{where}, found '{text}': a component is '.x' or '.y' (write '{reg}.x' or '{reg}.y')",
                t.pos,
            )
        if spec == "X" and not REGISTERS[reg].writable:
            raise self.error(f"{where}, found read-only component '{text}'", t.pos)
        return text

    def number_arg(self, node: str, pos: int, spec: str) -> float | int:
        t = self.next()
        lo, hi = PARAM_RANGES[spec]
        want = _KIND_WORDS[spec]
        where = f"argument {pos} of '{node}' must be {want}"
        if t.type != NUMBER:
            found = _found(t)
            if t.type == NAME and t.text in REGISTERS:
                found = f"register '{t.text}'"
            elif t.type == NAME and t.text in READABLE_COMPONENTS:
                found = f"component '{t.text}'"
            elif t.type == NAME and t.text in _NON_FINITE_WORDS:
                found = f"'{t.text}' (numbers must be finite)"
            raise self.error(f"{where}, found {found}", t.pos)
        x = float(t.text)
        if not math.isfinite(x):
            raise self.error(
                f"{where}, found '{t.text}', which is not finite (too large for a float)", t.pos
            )
        if spec == "N":
            if x != int(x) or not (lo <= x <= hi):
                raise self.error(f"{where} from {int(lo)} to {int(hi)}, found {t.text}", t.pos)
            return int(x)
        if not (lo <= x <= hi):
            raise self.error(f"{where} in [{_fmt(lo)}, {_fmt(hi)}], found {t.text}", t.pos)
        return x


def _depth(tree: Node) -> int:
    """Depth in nodes, without recursion."""
    deepest = 0
    stack = [(tree, 1)]
    while stack:
        node, d = stack.pop()
        deepest = max(deepest, d)
        stack.extend((c, d + 1) for c in node.children)
    return deepest


def _found(t: Token) -> str:
    """A token as a message's 'found ...': a '(' starts a tree."""
    return "a tree" if t.type == LPAREN else t.describe()


def _did_you_mean(word: str, choices: Iterable[str]) -> str:
    close = difflib.get_close_matches(word, list(choices), n=1, cutoff=0.84)
    return f" (did you mean '{close[0]}'?)" if close else ""


def _fmt(x: float) -> str:
    return str(int(x)) if x == int(x) else str(x)


def _arity_words(signature: tuple[str, ...]) -> str:
    fixed = [s for s in signature if s != "C+"]
    n = len(fixed)
    text = f"{n} argument{'s' if n != 1 else ''}"
    if "C+" in signature:
        text = f"at least {n + 1} arguments"
    return f"{text} ({' '.join(signature)})"


def parse_program(source: str | bytes, filename: str = "<input>") -> Program:
    """Parse a whole file: its defines and its root tree."""
    if isinstance(source, bytes):
        source = decode(source, filename)
    return _Parser(normalise_newlines(source), filename).parse_file()


def parse(source: str | bytes, filename: str = "<input>") -> Node:
    """Parse a file's text to its root tree, defines expanded."""
    return parse_program(source, filename).root


def normalise_newlines(text: str) -> str:
    """CRLF and lone CR line ends as LF, so that comments end and lines count the same
    whatever system wrote the file."""
    return text.replace("\r\n", "\n").replace("\r", "\n") if "\r" in text else text


def decode(data: bytes, filename: str = "<input>") -> str:
    """UTF-8 text of a file, or a ParseError at the first bad byte."""
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        prefix = data[: e.start].decode("utf-8").removeprefix("\ufeff")
        raise ParseError(
            f"file is not valid UTF-8: invalid byte 0x{data[e.start]:02x}", prefix, len(prefix), filename
        ) from None
    if text.startswith("\ufeff"):
        text = text[1:]
    return text


def read_bounded(f: BinaryIO, filename: str) -> bytes:
    """At most ``MAX_SOURCE_BYTES`` of a binary stream, or a ParseError if there is more."""
    data = f.read(MAX_SOURCE_BYTES + 1)
    if len(data) > MAX_SOURCE_BYTES:
        raise ParseError(f"file is larger than {MAX_SOURCE_BYTES // (1024 * 1024)} MiB, the most "
                         "a btlang file may hold", "", 0, filename)
    return data


STDIN = "-"


def display_name(path: str) -> str:
    """How messages name ``path`` (``-`` is standard input)."""
    return "<stdin>" if path == STDIN else path


def read_source(path: str) -> bytes:
    """The bytes of a btlang file (``-``: standard input), at most ``MAX_SOURCE_BYTES``, or a
    BtlangError naming the file."""
    if path == STDIN:
        if sys.stdin is None:  # started with standard input closed (<&-)
            raise BtlangError("<stdin>: error: cannot read standard input: it is closed")
        try:
            return read_bounded(sys.stdin.buffer, display_name(path))
        except OSError as e:
            raise BtlangError(f"<stdin>: error: cannot read standard input: {e.strerror}") from None
    try:
        with open(path, "rb") as f:
            return read_bounded(f, path)
    except IsADirectoryError:
        raise BtlangError(f"{path}: error: is a directory, expected a .bt file") from None
    except OSError as e:
        raise BtlangError(f"{path}: error: cannot read file: {e.strerror}") from None


def parse_file(path: str) -> Program:
    """Read and parse one file (``-``: standard input); errors are ``BtlangError`` with the file,
    and for bad text its line and column."""
    return parse_program(read_source(path), display_name(path))
