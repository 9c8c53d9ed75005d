"""``btc fmt``'s comment keeping: comments between top-level forms survive, in
order, and formatting a formatted file changes nothing."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from btlang.parser import parse_program, to_text
from btlang.parser.formatter import canonical_text
from btlang.testing import trees

comment = st.text(st.sampled_from("abc xyz;θ()"), max_size=12).map(lambda s: ";" + s)
gap = st.lists(st.tuples(comment, st.sampled_from(["\n", "\n\n", "  \n\n\n"])), max_size=3)
separator = st.sampled_from(["\n", "\n\n", " ", "  \t"])


@st.composite
def commented_files(draw) -> tuple[str, list[str]]:
    forms = [f"(define d{i} {to_text(draw(trees(max_leaves=5)))})" for i in range(draw(st.integers(0, 2)))]
    forms.append(to_text(draw(trees(max_leaves=8)), width=draw(st.integers(20, 100))))
    text, comments = "", []
    for form in forms + [None]:
        for c, end in draw(gap):
            text += c + end
            comments.append(c.rstrip())
        if form is not None:
            text += form + draw(separator)
    return text, comments


@settings(max_examples=120, deadline=None)
@given(commented_files())
def test_comments_between_forms_survive_in_order_and_formatting_is_idempotent(case):
    source, comments = case
    text, found = canonical_text(source, "f.bt", 88, keep_defines=True)
    assert not found.inner
    kept = [line.split(";", 1)[1] for line in text.splitlines() if ";" in line]
    assert kept == [c[1:] for c in comments]
    assert canonical_text(text, "f.bt", 88, keep_defines=True)[0] == text
    before, after = parse_program(source), parse_program(text)
    assert after.root == before.root and after.defines == before.defines
