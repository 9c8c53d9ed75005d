"""btc explain: a tree as a piecewise control law, and --check against the interpreter (docs/explain.md).

The interpreter is the independent oracle: the law is derived symbolically and evaluated by its own
float32 evaluator, then compared with ``Interpreter.tick`` on random sensor histories."""

import json

import numpy as np
import pytest

from btlang.ast import with_prefix
from btlang.cli.cmd_explain import sensor_model
from btlang.cli.main import main
from btlang.explainer import NotExact, comment_names, explain_tree, law_lines, mutated
from btlang.explainer.check import check_law
from btlang.gp.config import GPConfig
from btlang.gp.generate import random_tree
from btlang.parser import parse, parse_file

PAPER = "examples/806768.bt"
MODEL = sensor_model()


def paper_law():
    with open(PAPER, encoding="utf-8") as f:
        source = f.read()
    return explain_tree(parse_file(PAPER).root, comment_names(source))


def run(capsys, *argv):
    rc = main(["explain", *argv])
    out, err = capsys.readouterr()
    return rc, out, err


def test_806768_is_eq5_with_avoidance_and_the_papers_parameters(capsys):
    rc, out, err = run(capsys, PAPER)
    assert rc == 0 and err == ""
    lines = out.splitlines()
    assert lines[0] == (f"{PAPER}: 3 behaviours, 4 parameters; the tree is already reduced (9 nodes)")
    assert "parameters (named in the file's comments):" in lines
    assert "  A = 6.55   line 6: maddc vgoal.y vprox.x vup.y 6.55" in lines
    assert "  B = -20.7  line 5: maddc vgoal.x vblue.y vup.x -20.7" in lines
    assert "  C = 39°    line 8: rotav vgoal vfwd 39" in lines
    assert "  D = 12.3   line 9: mulas vgoal vblue 12.3" in lines
    assert "B0 (avoid)  acting line 2: avoiding  status R" in lines
    assert "          max(ir) > 0.1" in lines
    assert "  vgoal = -vprox" in lines
    assert "B1  acting line 6: maddc vgoal.y vprox.x vup.y 6.55  status S" in lines
    assert "          max(ir) <= 0.1 and vblue.y = 0 and vblue.x > 0" in lines
    assert "  vgoal = (vblue.y + B·vup.x, vprox.x + A·vup.y)" in lines
    assert "        = (vblue.y - 20.7·vup.x, vprox.x + 6.55·vup.y)" in lines
    assert "B2  acting line 9: mulas vgoal vblue 12.3  status S" in lines
    assert "          max(ir) <= 0.1 and (vblue.y != 0 or vblue.x <= 0)" in lines
    assert "  vgoal = (1, ∠C) + D·vblue" in lines
    assert "        = (1, ∠39°) + 12.3·vblue" in lines
    assert lines.count("  vscr  unchanged") == 3
    assert not any(line.startswith("history:") for line in lines)  # a pure function of the sensors


def test_806768_json_is_the_same_law(capsys):
    rc, out, _ = run(capsys, PAPER, "--json")
    assert rc == 0
    d = json.loads(out)
    assert d["exact"] is True and d["reduced"] is False and d["nodes"] == 9
    params = {p["name"]: (p["value"], p["uses"][0]["line"], p["named_by"]) for p in d["parameters"]}
    assert params == {"A": (6.55, 6, "comment"), "B": (-20.7, 5, "comment"),
                      "C": (39.0, 8, "comment"), "D": (12.3, 9, "comment")}
    b0, b1, b2 = d["behaviours"]
    assert (b0["name"], b0["label"], b0["acting"], b0["status"]) == ("B0", "avoid", 1, "R")
    assert (b1["name"], b1["acting_line"], b2["name"], b2["acting_line"]) == ("B1", 6, "B2", 9)
    assert [(c["kind"], c["holds"]) for c in b1["conditions"]] == [("avoid", False), ("bfront", True)]
    assert [(c["kind"], c["holds"]) for c in b2["conditions"]] == [("avoid", False), ("bfront", False)]
    assert b1["writes"]["vgoal"]["formula"] == "(vblue.y + B·vup.x, vprox.x + A·vup.y)"
    assert b2["writes"]["vgoal"]["formula_numbers"] == "(1, ∠39°) + 12.3·vblue"
    assert b1["writes"]["vscr"]["changed"] is False
    x = b1["writes"]["vgoal"]["x"]  # vblue.y + B*vup.x as an expression tree
    assert x == {"op": "add", "args": [
        {"op": "sensor", "name": "vblue.y"},
        {"op": "mul", "args": [{"op": "const", "value": float(np.float32(-20.7)), "param": "B",
                                "number": -20.7}, {"op": "sensor", "name": "vup.x"}]}]}


def test_without_comments_the_parameters_are_named_in_preorder():
    law = explain_tree(parse_file(PAPER).root)
    named = [(p.name, p.value) for p in law.parameters]
    assert named == [("A", -20.7), ("B", 6.55), ("C", 39.0), ("D", 12.3)]
    assert all(p.named_by == "preorder" for p in law.parameters)


def test_comment_names_need_an_unambiguous_number():
    assert comment_names("; A = 6.55, B = -20.7\n; X := S1 + K*S2; A = 7\n(x)") == {"B": -20.7}
    law = explain_tree(parse("(sel avoiding (seq (movcv vgoal 2 30) (mulas vgoal vblue 2)))"), {"Q": 2.0})
    assert [(p.name, len(p.uses)) for p in law.parameters] == [("Q", 2), ("A", 1)]  # one 2, used twice
    law = explain_tree(parse("(sel avoiding (seq (movcv vgoal 2 30) (mulas vgoal vblue 3)))"), {"Q": 3.0})
    assert [p.name for p in law.parameters] == ["A", "B", "Q"]


@pytest.mark.parametrize("path", [PAPER, "examples/pusher.bt", "examples/forward.bt"])
def test_check_passes_on_the_examples(capsys, path):
    rc, out, err = run(capsys, path, "--check", "150", "--ticks", "12")
    assert (rc, err) == (0, "")
    assert out == "checked 150 histories x 12 ticks: the law matches the interpreter\n"


def test_a_wrong_law_is_caught():
    law = paper_law()
    r = check_law(mutated(law, "D", 12.31), 50, 10, 0, MODEL)
    assert not r.ok and r.counterexample.what == "vgoal" and "(by B2)" in r.counterexample.law
    r = check_law(mutated(law, "B", -20.6), 50, 10, 0, MODEL)
    assert not r.ok and "(by B1)" in r.counterexample.law
    assert check_law(law, 50, 10, 0, MODEL).ok


def test_cli_reports_a_counterexample_with_a_replay(capsys, monkeypatch):
    import btlang.cli.cmd_explain as cmd

    real = cmd.explain_tree
    monkeypatch.setattr(cmd, "explain_tree", lambda t, n: mutated(real(t, n), "C", 40.0))
    rc, out, _ = run(capsys, PAPER, "--check", "20")
    assert rc == 1
    first, replay = out.splitlines()
    assert first.startswith("counterexample: history 1, tick 11: vgoal: the interpreter gives (0.777146, ")
    assert first.endswith(" (by B2)")
    assert replay.startswith(f"replay: btc tick {PAPER} --seed 1 --sensors '[{{\"vblue\": ")
    assert len(json.loads(replay.split(" --sensors ")[1].strip("'"))) == 12  # ticks 0..11


def _trees(n, seed, exclude=()):
    rng = np.random.default_rng(seed)
    config = GPConfig(exclude=exclude)
    return [with_prefix(random_tree(rng, 5, "full" if i % 2 else "grow", config=config)) for i in range(n)]


def test_check_passes_on_random_trees_without_memory():
    for i, tree in enumerate(_trees(60, 7, exclude=("seqm", "selm", "repeat"))):
        law = explain_tree(tree)
        assert not law.memory_nodes and all(not b.state for b in law.behaviours)
        r = check_law(law, 15, 8, i, MODEL)
        assert r.ok, (tree, r.counterexample)


def test_check_passes_on_random_trees_with_memory_and_randomness():
    seen_memory = seen_keys = 0
    for i, tree in enumerate(_trees(40, 11)):
        try:
            law = explain_tree(tree)
        except NotExact:
            continue
        seen_memory += bool(law.memory_nodes)
        seen_keys += bool(law.keys)
        r = check_law(law, 15, 8, i, MODEL)
        assert r.ok, (tree, r.counterexample)
    assert seen_memory and seen_keys


def test_a_memory_tree_is_a_state_machine():
    tree = parse("(sel avoiding (seqm bfront (repeat 2 (movcv vgoal 1 90)) (movv vgoal vblue)))")
    law = explain_tree(tree, reduce=False)
    assert law.memory_nodes == (2, 4)
    text = "\n".join(law_lines(law, "t.bt"))
    assert "make the law a state machine" in text
    assert "  state   3:seqm@2 5:repeat 1/2   (memory at the start of the tick)" in text
    assert "  next    3:seqm@1 5:repeat 0/2" in text  # the 2nd success: repeat and seqm move on
    assert check_law(law, 200, 12, 3, MODEL).ok


def test_registers_and_random_draws_are_inputs_of_the_law():
    tree = parse("(sel avoiding (seq (prob 0.25 :key 3) (mulas vgoal vblue 2)) (movv vscr vgoal))")
    law = explain_tree(tree, reduce=False)  # the reducer would drop the dead write to vscr
    text = "\n".join(law_lines(law, "t.bt"))
    assert "history: some behaviours read prev.R: the registers of the previous tick" in text
    assert "history: u3: the tick's random number for each :key (btlang.rng.rand01)" in text
    assert "          max(ir) <= 0.1 and u3 < A" in text
    assert "  vgoal = sat(prev.vgoal + B·vblue)" in text  # prev.vgoal may be up to 1e6
    assert "  vscr  = prev.vgoal" in text
    assert "B2  no node writes vgoal  status S" in text
    assert check_law(law, 100, 20, 0, MODEL).ok


def test_saturation_is_kept_where_it_can_act():
    tree = parse("(sel avoiding (seq (mulas vgoal vattr 1000) (addv vscr vblue vup)))")
    law = explain_tree(tree, reduce=False)
    text = "\n".join(law_lines(law, "t.bt"))
    assert "  vgoal = sat(prev.vgoal + A·vattr)" in text
    assert "  vscr  = vblue + vup" in text  # |vblue + vup| <= 2: no saturation
    assert check_law(law, 100, 20, 0, MODEL).ok


def test_too_many_cases_are_refused_exactly(capsys, tmp_path):
    parts = " ".join(f"(sel (ifanglt vup {k}) (mulas vgoal vblue {k}))" for k in range(1, 10))
    path = tmp_path / "wide.bt"
    path.write_text(f"(sel avoiding (seq {parts}))\n", encoding="utf-8")
    rc, out, err = run(capsys, str(path))
    assert (rc, out) == (1, "")
    assert err == "btc explain: error: the law has 513 cases, more than 256: too many to state exactly\n"


def test_bad_input(capsys, tmp_path):
    bad = tmp_path / "bad.bt"
    bad.write_text("(sel avoiding (seq bfront)\n", encoding="utf-8")
    rc, out, err = run(capsys, str(bad))
    assert (rc, out) == (1, "")
    assert err == f"{bad}:1:26: error: 'seq' needs at least 2 children, found 1\n"
    missing = tmp_path / "missing.bt"
    rc, out, err = run(capsys, str(missing))
    assert (rc, err) == (1, f"{missing}: error: cannot read file: No such file or directory\n")
    rc, _, err = run(capsys, PAPER, "--check", "0")
    assert (rc, err) == (2, "btc explain: error: --check must be at least 1, found 0\n")
    rc, _, err = run(capsys, PAPER, "--check", "5", "--ticks", "0")
    assert (rc, err) == (2, "btc explain: error: --ticks must be at least 1, found 0\n")


def test_every_node_kind_in_the_table_has_a_symbolic_meaning():
    """A kind added to the node table without its case in btlang/explainer/law.py would make
    btc explain refuse every tree using it: explain and check one node of each kind."""
    from btlang.ast import Node, assign_keys
    from btlang.nodes import NODES

    vals = {"W": "vgoal", "V": "vblue", "X": "vgoal.y", "S": "vblue.x", "K": 1.5, "A": 30.0, "P": 0.5, "N": 2}
    for kind in NODES.values():
        args = (*(vals[a] for a in kind.params), *(Node("success") for _ in range(kind.n_children_min)))
        tree = with_prefix(assign_keys(Node(kind.name, args)))
        law = explain_tree(tree, reduce=False)
        result = check_law(law, 20, 6, seed=1, model=sensor_model())
        assert result.ok, (kind.name, result)
