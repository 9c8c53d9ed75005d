"""Fixture folders: every invalid file fails with its exact message and LINE:COL
(written on its first line as ``; expect: LINE:COL: error: MESSAGE``); every valid
file parses, round-trips and formats to its ``.expected`` canonical text."""

from __future__ import annotations

from pathlib import Path

import pytest

from btlang.errors import ParseError
from btlang.parser import decode, parse, parse_file, program_to_text, to_text
from btlang.parser.formatter import canonical_text
from btlang.parser.printer import WIDTH

FIXTURES = Path(__file__).parent / "fixtures"
INVALID = sorted((FIXTURES / "invalid").glob("*.bt"))
VALID = sorted((FIXTURES / "valid").glob("*.bt"))
EXPECT_PREFIX = b"; expect: "


def test_fixture_folders_are_populated():
    assert len(INVALID) >= 40 and len(VALID) >= 8


@pytest.mark.parametrize("path", INVALID, ids=lambda p: p.stem)
def test_invalid_file_reports_its_exact_error(path: Path):
    first_line = path.read_bytes().split(b"\n", 1)[0]
    assert first_line.startswith(EXPECT_PREFIX), "invalid fixtures start with '; expect: ...'"
    expected = f"{path}:{first_line[len(EXPECT_PREFIX):].decode('utf-8')}"
    with pytest.raises(ParseError) as err:
        parse_file(str(path))
    assert str(err.value) == expected


@pytest.mark.parametrize("path", VALID, ids=lambda p: p.stem)
def test_valid_file_round_trips(path: Path):
    program = parse_file(str(path))
    root = program.root
    assert parse(to_text(root)) == root
    assert parse(to_text(root, width=30)) == root
    library = program_to_text(program, keep_defines=True)
    again = parse_file_text(library)
    assert again.root == root and again.defines == program.defines
    assert program_to_text(again, keep_defines=True) == library


@pytest.mark.parametrize("path", VALID, ids=lambda p: p.stem)
def test_valid_file_formats_to_expected_text(path: Path):
    source = decode(path.read_bytes(), str(path))
    expected = path.with_suffix(".expected").read_text(encoding="utf-8")
    text, _ = canonical_text(source, str(path), WIDTH, keep_defines=True)
    assert text == expected
    assert canonical_text(text, str(path), WIDTH, keep_defines=True)[0] == text  # idempotent


def parse_file_text(text: str):
    from btlang.parser import parse_program

    return parse_program(text, "<again>")
