"""``btc tune`` and ``btlang.analysis.tune``: constants found and replaced, CMA-ES finding a known
optimum, Welch's test, bad input, and one cheap end-to-end run checked against ``btc sim``."""

import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from btlang.analysis import tune
from btlang.analysis.tune import cma_maximise, compare, round_value, substitute, tunable_constants
from btlang.ast import Node, flatten, with_prefix
from btlang.cli.main import main
from btlang.errors import BtlangError
from btlang.gp.generate import random_tree
from btlang.parser import parse, parse_file, to_text

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
PAPER = EXAMPLES / "806768.bt"


def float_args(tree: Node) -> list[tuple[int, int, float]]:
    """The oracle: (btc show number, argument number from 1, value) of every real number in the
    tree (the parser and the generator keep K, A and P as float, N counts as int)."""
    return [(f.index + 1, j, a) for f in flatten(tree) for j, a in enumerate(f.node.args, start=1)
            if type(a) is float]


# -- constants ---------------------------------------------------------------------------------

def test_the_paper_tree_has_its_four_constants_where_btc_show_puts_them():
    tree = parse_file(str(PAPER)).root
    cs = tunable_constants(tree)
    assert [(c.node, c.arg, c.code, c.op, c.value) for c in cs] == [
        (5, 4, "K", "maddc", -20.7), (6, 4, "K", "maddc", 6.55), (8, 3, "A", "rotav", 39.0),
        (9, 3, "K", "mulas", 12.3)]
    assert [c.name for c in cs] == ["node 5 arg 4", "node 6 arg 4", "node 8 arg 3", "node 9 arg 3"]
    assert [c.node for c in tunable_constants(tree, [9, 5])] == [5, 9]


def test_the_hand_tuning_is_the_paper_tree_with_the_four_constants_substituted():
    tree = parse_file(str(PAPER)).root
    hand = parse_file(str(EXAMPLES / "806768_tuned.bt")).root
    assert substitute(tree, tunable_constants(tree), [-48, 2, 70.3, 48]) == hand


def test_node_choices_outside_the_tree_or_without_constants_are_refused():
    tree = parse_file(str(PAPER)).root
    with pytest.raises(BtlangError, match=r"^--nodes 12: the tree has 9 nodes"):
        tunable_constants(tree, [5, 12])
    with pytest.raises(BtlangError, match=r"^--nodes 4: node 4 \(bfront\) has no constants to tune$"):
        tunable_constants(tree, [4])
    assert tunable_constants(parse("(sel avoiding (repeat 3 (movv vgoal vblue)))")) == []  # N is a count


def test_probabilities_and_angles_are_constants_and_keys_survive():
    tree = parse("(sel avoiding (seq (prob 0.25 :key 3) (ifanglt vblue 30) (movcv vgoal 1 -45)))")
    cs = tunable_constants(tree)
    assert [(c.node, c.code, c.value) for c in cs] == [(4, "P", 0.25), (5, "A", 30.0), (6, "K", 1.0),
                                                       (6, "A", -45.0)]
    new = substitute(tree, cs, [2.0, 200.0, 0.123456, -0.0])  # clipped to the legal ranges, rounded
    assert to_text(new) == "(sel avoiding (seq (prob 1 :key 3) (ifanglt vblue 180) (movcv vgoal 0.1235 0)))"
    assert parse(to_text(new)) == new


@pytest.mark.parametrize(("code", "x", "want"), [
    ("K", 12.34567, 12.35), ("K", -0.000123456, -0.0001235), ("K", 48.0, 48.0), ("K", 123456.0, 1000.0),
    ("A", -181.0, -180.0), ("P", -0.5, 0.0), ("K", -0.0, 0.0)])
def test_rounding_keeps_four_significant_digits_inside_the_range(code, x, want):
    got = round_value(code, x)
    assert got == want and math.copysign(1.0, got) == math.copysign(1.0, want)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(2, 6), st.randoms(use_true_random=False))
def test_substitution_touches_exactly_the_chosen_constants(seed, depth, rnd):
    tree = with_prefix(random_tree(np.random.default_rng(seed), depth))
    numbers = float_args(tree)
    cs = tunable_constants(tree)
    assert [(c.node, c.arg, c.value) for c in cs] == numbers
    same = substitute(tree, cs, [c.value for c in cs], rounded=False)
    assert same == tree and to_text(same) == to_text(tree)
    if not cs:
        return
    nodes = sorted({c.node for c in cs if rnd.random() < 0.5} or {cs[0].node})
    chosen = tunable_constants(tree, nodes)
    values = [round_value(c.code, c.value + 1.0 + rnd.random()) for c in chosen]
    new = substitute(tree, chosen, values)
    want = {(c.node, c.arg): v for c, v in zip(chosen, values, strict=True)}
    for (node, arg, old), (node2, arg2, now) in zip(numbers, float_args(new), strict=True):
        assert (node, arg) == (node2, arg2)
        assert now == want.get((node, arg), old)
    for a, b in zip(flatten(tree), flatten(new), strict=True):  # shape, operators, registers, keys kept
        assert (a.node.op, a.node.key, a.children) == (b.node.op, b.node.key, b.children)
        assert [x for x in a.node.args if type(x) is not float and not isinstance(x, Node)] == \
               [x for x in b.node.args if type(x) is not float and not isinstance(x, Node)]
    assert parse(to_text(new)) == new


# -- the optimiser and the statistics ----------------------------------------------------------

TARGET = np.array([3.0, -40.0, 70.0, 48.0])


def quadratic(values: np.ndarray, generation: int) -> np.ndarray:
    return -(((values - TARGET) / np.array([1.0, 10.0, 10.0, 10.0])) ** 2).sum(axis=1)


def test_cma_finds_the_maximum_of_a_quadratic_reproducibly_within_its_budget():
    x0, scales = [6.55, -20.7, 39.0, 12.3], [6.55, 20.7, 39.0, 12.3]
    bounds = [(-1000.0, 1000.0), (-1000.0, 1000.0), (-180.0, 180.0), (-1000.0, 1000.0)]
    calls = []

    def objective(values, generation):
        calls.append((len(values), generation))
        return quadratic(values, generation)

    r = cma_maximise(objective, x0, scales, bounds, evals=500, seed=7, popsize=8)
    assert np.allclose(r.values, TARGET, atol=0.05) and np.allclose(r.best_values, TARGET, atol=0.5)
    assert r.evals == 496 and r.stop == "budget" and len(r.history) == 62  # whole generations only
    assert calls == [(8, g) for g in range(62)]
    assert r.best_objective == max(g.best for g in r.history) <= 0
    again = cma_maximise(quadratic, x0, scales, bounds, evals=500, seed=7, popsize=8)
    assert again.values == r.values


def test_cma_keeps_to_the_bounds_and_tunes_one_constant():
    r = cma_maximise(lambda v, g: v[:, 0], [10.0], [10.0], [(-180.0, 180.0)], evals=200, seed=0)
    assert 179.0 < r.values[0] <= 180.0 and all(g.centre[0] <= 180.0 for g in r.history)


def test_welch_comparison_matches_the_formula():
    from scipy import stats

    rng = np.random.default_rng(1)
    before, after = rng.normal(0.25, 0.04, 300), rng.normal(0.27, 0.06, 200)
    c = compare(before, after)
    va, vb = after.var(ddof=1) / 200, before.var(ddof=1) / 300
    t = (after.mean() - before.mean()) / math.sqrt(va + vb)
    df = (va + vb) ** 2 / (va**2 / 199 + vb**2 / 299)
    assert c.t == pytest.approx(t, rel=1e-12) and c.p == pytest.approx(2 * stats.t.sf(abs(t), df), rel=1e-9)
    assert c.n == 300 and c.mean_before == pytest.approx(before.mean())
    assert c.std_after == pytest.approx(after.std(ddof=1))
    with pytest.raises(BtlangError):
        compare([1.0], [1.0, 2.0])


# -- the command -------------------------------------------------------------------------------

def test_bad_input_is_one_line_and_exit_1(tmp_path, capsys):
    bare = tmp_path / "bare.bt"
    bare.write_text("(sel avoiding (seq bfront (movv vgoal vblue)))\n")
    assert main(["tune", str(bare), "-o", str(tmp_path / "out.bt")]) == 1
    assert capsys.readouterr().err == f"btc tune: error: {bare}: the tree has no constants to tune\n"
    assert main(["tune", str(PAPER), "-o", str(tmp_path / "out.bt"), "--nodes", "5,12"]) == 1
    assert capsys.readouterr().err == ("btc tune: error: --nodes 12: the tree has 9 nodes "
                                       "(btc show numbers them 1..)\n")
    assert not (tmp_path / "out.bt").exists()


@pytest.mark.parametrize("flags", [
    ["--robots", "17"], ["--seed", "5", "--compare-seed", "5"], ["--compare-runs", "1"],
    ["--popsize", "1"], ["--sims", "4096", "--popsize", "8"], ["--evals", "3", "--popsize", "4"],
    ["--figure", "tune.pdf"], ["--json", "same.json", "--csv", "same.json"]])
def test_bad_sizes_and_outputs_are_bad_usage(tmp_path, capsys, monkeypatch, flags):
    monkeypatch.chdir(tmp_path)
    assert main(["tune", str(PAPER), "-o", "out.bt", *flags]) == 2
    err = capsys.readouterr().err
    assert err.startswith("btc tune: error: ") and err.count("\n") == 1
    assert list(tmp_path.iterdir()) == []


def test_an_address_without_ray_or_one_that_does_not_answer_is_refused(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    flags = ["tune", str(PAPER), "-o", "out.bt", "--json", "t.json"]
    assert main([*flags, "--address", "127.0.0.1:6379"]) == 2
    assert capsys.readouterr().err == "btc tune: error: --address needs --engine ray\n"
    assert main([*flags, "--engine", "ray", "--address", "127.0.0.1:1"]) == 1
    assert capsys.readouterr().err == ("btc tune: error: cannot reach the Ray cluster at 127.0.0.1:1: "
                                       "Connection refused (is `ray start --head` running there?)\n")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("flags", [["--nodes", "5,x"], ["--single-weight", "1.5"], ["--evals", "0"]])
def test_bad_flag_values_are_refused_by_the_parser(tmp_path, flags):
    with pytest.raises(SystemExit) as e:
        main(["tune", str(PAPER), "-o", str(tmp_path / "out.bt"), *flags])
    assert e.value.code == 2


def test_an_interrupted_tuning_writes_nothing(tmp_path, capsys, monkeypatch):
    def stop(self, trees, generation):
        raise KeyboardInterrupt

    monkeypatch.setattr(tune.SwarmObjective, "__call__", stop)
    out = tmp_path / "out.bt"
    assert main(["tune", str(PAPER), "-o", str(out), "--json", str(tmp_path / "t.json"),
                 "--figure", str(tmp_path / "t.png")]) == 130
    assert capsys.readouterr().err == "btc tune: interrupted\n"
    assert list(tmp_path.iterdir()) == []


def test_a_small_tuning_writes_a_tree_a_table_and_a_figure_that_btc_sim_agrees_with(tmp_path, capsys):
    from scipy import stats

    out, js, fig = tmp_path / "tuned.bt", tmp_path / "tune.json", tmp_path / "tune.png"
    rc = main(["tune", str(PAPER), "-o", str(out), "--nodes", "5,9", "--robots", "2", "--seconds", "5",
               "--sims", "8", "--popsize", "4", "--evals", "9", "--compare-runs", "16", "--seed", "3",
               "--json", str(js), "--figure", str(fig)])
    assert rc == 0
    printed = capsys.readouterr().out
    assert "node 5 arg 4 (maddc K)" in printed and "Welch p, 2 robots" in printed
    original = parse_file(str(PAPER)).root
    tuned = parse_file(str(out)).root
    header = " ".join(ln.lstrip("; ") for ln in out.read_text().splitlines() if ln.startswith(";"))
    assert header.startswith(f"{out}: {PAPER} with its constants tuned by btc tune")
    report = json.loads(js.read_text())
    cons = report["constants"]
    assert [(c["node"], c["arg"], c["original"]) for c in cons] == [(5, 4, -20.7), (9, 3, 12.3)]
    assert [c.value for c in tunable_constants(tuned, [5, 9])] == [c["tuned"] for c in cons]
    assert [c.value for c in tunable_constants(tuned, [6, 8])] == [6.55, 39.0]  # not chosen: unchanged
    assert substitute(original, tunable_constants(original, [5, 9]), [c["tuned"] for c in cons]) == tuned
    assert report["evals"] == 8 and len(report["history"]) == 2  # two whole generations of 4
    before, after = np.array(report["fitness_before"]), np.array(report["fitness_after"])
    cmp = report["comparison"]
    assert len(before) == len(after) == cmp["n"] == 16
    assert cmp["mean_before"] == pytest.approx(before.mean())
    assert cmp["mean_after"] == pytest.approx(after.mean())
    welch = stats.ttest_ind(after, before, equal_var=False)
    assert cmp["p"] == pytest.approx(welch.pvalue) and cmp["t"] == pytest.approx(welch.statistic)
    rows = {r["parameter"]: r for r in report["rows"]}
    assert rows["fitness mean, 2 robots"]["tuned"] == pytest.approx(after.mean())
    assert fig.read_bytes()[:4] == b"\x89PNG"
    # The comparison is what btc sim reports for the same trees, seed and scenario ids.
    capsys.readouterr()
    for path, want in ((out, after), (PAPER, before)):
        assert main(["sim", str(path), "--sims", "16", "--seed", "1000003", "--robots", "2", "--seconds", "5",
                     "--json"]) == 0
        assert json.loads(capsys.readouterr().out)["fitness"] == pytest.approx(want.tolist(), abs=1e-12)


def test_the_verdict_says_whether_tuning_helped():
    from btlang.analysis.tune import compare
    from btlang.cli.cmd_tune import verdict

    rng = np.random.default_rng(1)
    base = rng.normal(0.25, 0.05, 500)
    assert verdict(compare(base, base + 0.05)).startswith("verdict: the tuned tree is fitter")
    assert "not significantly fitter" in verdict(compare(base, base[::-1] + 1e-4))
    worse = verdict(compare(base, base - 0.05))
    assert "NOT fitter" in worse and "keep the original" in worse
