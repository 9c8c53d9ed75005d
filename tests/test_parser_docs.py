"""The language reference (docs/language.md) documents every node kind and
register of the table, with the table's signature, group and access."""

from __future__ import annotations

import re
from pathlib import Path

from btlang.nodes import NODES, REGISTERS

DOC = (Path(__file__).parent.parent / "docs" / "language.md").read_text(encoding="utf-8")


def table_rows() -> dict[str, list[str]]:
    rows = {}
    for line in DOC.splitlines():
        m = re.match(r"\| `([a-z_]+)` \|(.*)\|$", line)
        if m:
            rows.setdefault(m.group(1), [c.strip() for c in m.group(2).split("|")])
    return rows


def test_every_node_has_a_row_with_its_signature_and_group():
    rows = table_rows()
    for kind in NODES.values():
        assert kind.name in rows, f"node {kind.name} is not documented"
        signature, group = rows[kind.name][0], rows[kind.name][1]
        assert signature == (" ".join(kind.signature) or "—")
        assert group == kind.group


def test_every_register_has_a_row_with_its_access():
    rows = table_rows()
    for reg in REGISTERS.values():
        assert reg.name in rows, f"register {reg.name} is not documented"
        assert rows[reg.name][0] == ("W" if reg.writable else "V")
