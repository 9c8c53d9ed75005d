"""``btlang.perturb`` and ``btlang.scale``: the numbers and tables of ``btc perturb`` and ``btc
scale`` with the same arguments; their tables follow from their arrays; bad arguments are a
``UsageError`` naming them."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import btlang
from btlang.cli.main import main

ROOT = Path(__file__).resolve().parent.parent
TREE = ROOT / "examples" / "806768.bt"
FORWARD = ROOT / "examples" / "forward.bt"
WORLD = dict(robots=2, seconds=1.0)


@pytest.fixture(scope="module")
def study():
    tree = btlang.load(str(TREE))
    trees = {"806768": tree, "forward": btlang.load(str(FORWARD))}
    return btlang.perturb(trees, btlang.SimConfig(**WORLD), sims=60, bins=3, seed=4)


def test_perturb_gives_btc_perturbs_table(study, tmp_path, capsys):
    out = tmp_path / "perturb.json"
    assert main(["perturb", str(TREE), str(FORWARD), "--robots", "2", "--seconds", "1", "--sims", "60",
                 "--bins", "3", "--seed", "4", "--no-figure", "--json", str(out)]) == 0
    cli = json.loads(out.read_text())
    assert cli["rows"] == study.table()
    assert cli["rejected"] == study.rejected
    assert cli["mean_fitness"] == {name: float(f.mean()) for name, f in study.fitness.items()}


def test_the_table_follows_from_the_arrays(study):
    assert study.distance.shape == (60,) and set(study.fitness) == {"806768", "forward"}
    assert not study.distance.flags.writeable and not study.fitness["806768"].flags.writeable
    assert study.edges[0] == study.distance.min() and study.edges[-1] == study.distance.max()
    rows = study.table()
    assert [r["tree"] for r in rows] == ["806768"] * 3 + ["forward"] * 3
    for name in study.fitness:
        mine = [r for r in rows if r["tree"] == name]
        assert sum(r["runs"] for r in mine) == 60
        for k, row in enumerate(mine):
            lo, hi = study.edges[k], study.edges[k + 1]
            inside = (study.distance >= lo) & ((study.distance < hi) if k < 2 else (study.distance <= hi))
            assert row["runs"] == inside.sum()
            if inside.any():
                assert row["mean"] == pytest.approx(study.fitness[name][inside].mean())
                assert row["max"] == study.fitness[name][inside].max()
    # both trees ran from the same starts, and they behave differently from them
    assert not np.array_equal(study.fitness["806768"], study.fitness["forward"])


def test_the_figure_is_written(study, tmp_path):
    study.figure(tmp_path / "figure4a.png")
    assert (tmp_path / "figure4a.png").read_bytes()[:4] == b"\x89PNG"
    with pytest.raises(btlang.BtlangError):
        study.figure(tmp_path / "figure4a.gif")


def test_bad_arguments_name_themselves():
    tree = btlang.load(str(ROOT / "examples" / "forward.bt"))
    cases = [
        (dict(trees="(mr 1 1)"), "trees must be a tree or a non-empty mapping of names to trees, got str"),
        (dict(trees={}), "trees must be a tree or a non-empty mapping of names to trees, got dict"),
        (dict(trees={"": tree}), "trees must be named by non-empty strings, got ''"),
        (dict(trees={"a": "x"}), "trees['a'] must be a tree (from btlang.parse or btlang.load), got str"),
        (dict(sims=0), "sims must be 1 or more, got 0"),
        (dict(bins=1001), "bins must be 1..1000, got 1001"),
        (dict(seed=-1), "seed must be 0..4294967295, got -1"),
        (dict(sigma=(0.2, 0.2)), "sigma must be three finite numbers at least 0 (m, m, rad), got (0.2, 0.2)"),
        (dict(sigma=(0.2, -1, 1.5)),
         "sigma must be three finite numbers at least 0 (m, m, rad), got (0.2, -1, 1.5)"),
        (dict(engine="dask"), "engine must be one of 'local', 'ray', got 'dask'"),
        (dict(address="10.0.0.1:6379"), "address needs engine='ray'"),
        (dict(engine="ray", address=6379), "address must be a str (HOST:PORT), got int"),
        (dict(config="world"), "config must be a SimConfig (btlang.SimConfig(...)), got str"),
    ]
    for given, message in cases:
        arguments = {"trees": tree, "sims": 8, **given}
        with pytest.raises(btlang.UsageError) as raised:
            btlang.perturb(**arguments)
        assert str(raised.value) == message


def test_scale_gives_btc_scales_table_and_its_rows_follow_from_the_arrays(tmp_path):
    tree = btlang.load(str(TREE))
    sizes = btlang.scale(tree, [3, 1, 2], btlang.SimConfig(seconds=2.0), runs=12, seed=5)
    out = tmp_path / "scale.json"
    assert main(["scale", str(TREE), "--robots", "1-3", "--runs", "12", "--seconds", "2", "--seed", "5",
                 "--no-figure", "--json", str(out)]) == 0
    cli = json.loads(out.read_text())
    assert cli["rows"] == sizes.table()
    assert cli["superlinear_range"] == (list(sizes.superlinear) if sizes.superlinear else None)
    assert list(sizes.fitness) == [1, 2, 3]
    single = sizes.fitness[1].mean()
    for row in sizes.table():
        f = sizes.fitness[row["robots"]]
        assert f.shape == (12,) and not f.flags.writeable
        assert row["mean"] == pytest.approx(f.mean()) and row["std"] == pytest.approx(f.std(ddof=1))
        assert row["linear"] == pytest.approx(row["robots"] * single)
        assert row["superlinear"] == (None if row["robots"] == 1 else bool(f.mean() > row["robots"] * single))
    sizes.figure(tmp_path / "figure4b.svg")
    assert (tmp_path / "figure4b.svg").read_text().lstrip().startswith("<?xml")


def test_scales_bad_arguments_name_themselves():
    tree = btlang.load(str(FORWARD))
    for given, message in [
        (dict(sizes=[]), "sizes must be a non-empty sequence of swarm sizes 1..16, got []"),
        (dict(sizes=[0, 2]), "sizes must be swarm sizes 1..16, got 0"),
        (dict(sizes=[17]), "sizes must be swarm sizes 1..16, got 17"),
        (dict(sizes="1-16"), "sizes must be a non-empty sequence of swarm sizes 1..16, got '1-16'"),
        (dict(runs=1), "runs must be 2 or more, got 1"),
        (dict(engine="threads"), "engine must be one of 'local', 'ray', got 'threads'"),
    ]:
        with pytest.raises(btlang.UsageError) as raised:
            btlang.scale(tree, **{"sizes": [1], **given})
        assert str(raised.value) == message
    with pytest.raises(btlang.UsageError, match="tree must be a tree"):
        btlang.scale("(mr 1 1)")
