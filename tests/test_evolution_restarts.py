"""Island restarts (``EAConfig.restart_every``, ``restart_quarantine``): every P generations one
island in turn starts again from random trees and takes no migrants for Q generations. With an
injected evaluator (no simulator)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from btlang.ast import node_count
from btlang.errors import BtlangError
from btlang.evolution.config import EAConfig
from btlang.evolution.individual import tree_text
from btlang.evolution.run import Evolution


def size_fitness(trees, scenarios):
    """A deterministic, learnable fitness: smaller trees are fitter, with scenario noise."""
    return np.array([1.0 / node_count(t) + (int(s) * 2654435761 % 97) / 970.0
                     for t, s in zip(trees, scenarios, strict=True)])


def config(**kw) -> EAConfig:
    base: dict = dict(islands=3, pop=16, elite=4, migrants=3, generations=20, real_swarm=False, seed=2,
                      p_replace=1.0, rank="lcb", final_race=0.1, restart_every=4, restart_quarantine=5)
    base.update(kw)
    return EAConfig(**base)


def schedule(cfg: EAConfig) -> dict[int, list[int]]:
    """The restart generations of each island, counted the slow way from the documented rule."""
    race_start = cfg.total_generations - cfg.race_generations
    out: dict[int, list[int]] = {i: [] for i in range(cfg.island_offset, cfg.island_offset + cfg.islands)}
    turn = 0
    for g in range(1, cfg.total_generations):
        if g % cfg.restart_every == 0:
            island = cfg.island_offset + turn % cfg.islands
            turn += 1
            if g < race_start and g + cfg.restart_quarantine <= race_start:
                out[island].append(g)
    return out


@settings(max_examples=80, deadline=None)
@given(st.integers(2, 5), st.integers(0, 3), st.integers(1, 12), st.integers(0, 15), st.integers(1, 60),
       st.sampled_from([0.0, 0.1, 0.3]))
def test_islands_restart_in_turn_and_never_into_the_race(islands, offset, every, quarantine, generations,
                                                          race):
    cfg = config(islands=islands, island_offset=offset, restart_every=every, restart_quarantine=quarantine,
                 generations=generations, final_race=race)
    want = schedule(cfg)
    for island, gens in want.items():
        assert [g for g in range(generations + every) if cfg.restarts(island, g)] == gens
    assert not any(cfg.restarts(offset + islands, g) for g in range(generations))  # not this process's


def test_off_by_default_in_both_eas():
    for name in ("paper", "default"):
        cfg = EAConfig.preset(name, generations=50)
        assert cfg.restart_every == 0
        assert not any(cfg.restarts(i, g) for i in range(9) for g in range(50))


def test_a_restarted_island_is_all_new_random_trees_and_takes_no_migrants_in_quarantine():
    cfg = config()
    evo = Evolution.new(cfg, size_fitness)
    restarted = {g: i for i, gens in schedule(cfg).items() for g in gens}
    assert restarted == {4: 0, 8: 1, 12: 2}  # 16 + 5 > 18, where the race starts
    for generation in range(cfg.generations):
        before = {isl.index: {ind.id for ind in isl.population} for isl in evo.islands}
        report = evo.step()
        for k, isl in enumerate(evo.islands):
            mine = [g for g, i in restarted.items() if i == isl.index]
            if any(g <= generation < g + cfg.restart_quarantine for g in mine):
                assert report.migrants_in[k] == 0
            if generation + 1 in restarted and restarted[generation + 1] == isl.index:
                new = isl.population
                assert not {ind.id for ind in new} & before[isl.index]
                assert {ind.operator for ind in new} == {"init"} and {ind.n_evals for ind in new} == {0}
                assert all(ind.born == generation + 1 for ind in new)


def test_quarantine_is_what_keeps_migrants_out():
    """The same run with the quarantine ended early takes migrants into the restarted island."""
    arrivals = {}
    for q in (5, 0):
        cfg = config(restart_quarantine=q)
        evo = Evolution.new(cfg, size_fitness)
        got = []
        for generation in range(cfg.generations):
            report = evo.step()
            if 4 <= generation < 9:
                got.append(report.migrants_in[0])
        arrivals[q] = got
    assert arrivals[5] == [0] * 5 and sum(arrivals[0]) > 0


def test_the_real_swarm_never_loads_a_restarted_islands_unevaluated_trees():
    """A restart breeds random trees; until they are evaluated the island offers the fittest of
    its last evaluation (what the real swarm loads at a swap in that generation)."""
    cfg = config()
    evo = Evolution.new(cfg, size_fitness)
    for _ in range(4):  # generations 0..3; island 0 restarts into generation 4
        evo.step()
    isl = evo.islands[0]
    assert {ind.n_evals for ind in isl.population} == {0}
    offered = isl.fittest()
    assert offered.n_evals >= 1 and offered.id not in {ind.id for ind in isl.population}
    evo.step()  # evaluated: the new population's own fittest again
    assert isl.fittest() in isl.population and isl.fittest().n_evals >= 1


def test_a_longer_resume_does_not_quarantine_an_island_after_the_fact(tmp_path):
    """The quarantine is what the island recorded when it restarted, not a schedule recomputed for
    the resumed run's length: island 0's turn at generation 16 was skipped (16 + 5 > 18, where the
    race started), and the longer resumed run (its race from 27) does not make it one."""
    cfg = config(generations=20)
    part = Evolution.new(cfg, size_fitness, out_dir=tmp_path)
    for _ in range(17):
        part.step()
    part.checkpoint()
    assert part.islands[1].quarantine_end == 8 + 5 and part.islands[0].quarantine_end == 4 + 5
    rest = Evolution.resume(tmp_path, size_fitness, generations=30)
    assert rest.config.restarts(0, 16)  # what the longer run's schedule now says about the past
    got = rest.step()  # generation 17: no island is in quarantine, so migrants arrive as usual
    assert [isl.quarantine_end for isl in rest.islands] == [9, 13, 17]
    assert got.migrants_in[0] > 0


def test_restarts_need_two_islands():
    with pytest.raises(BtlangError, match=r"^bad evolution setting: restart_every needs two islands or more"):
        config(islands=1)


def test_a_run_with_restarts_resumes_exactly(tmp_path):
    cfg = config(generations=14)
    whole = Evolution.new(cfg, size_fitness)
    whole.run()
    part = Evolution.new(cfg, size_fitness, out_dir=tmp_path)
    for _ in range(6):  # inside island 0's quarantine (generations 4..8)
        part.step()
    part.checkpoint()
    rest = Evolution.resume(tmp_path, size_fitness)
    rest.run()
    assert [h.best for h in rest.history] == [h.best for h in whole.history]
    for a, b in zip(rest.islands, whole.islands, strict=True):
        assert [tree_text(i.tree) for i in a.population] == [tree_text(i.tree) for i in b.population]


@pytest.mark.parametrize("field,bad", [("restart_every", -1), ("restart_quarantine", -2),
                                       ("restart_every", 2_000_000)])
def test_bad_restart_settings_are_refused(field, bad):
    with pytest.raises(BtlangError, match=f"^bad evolution setting: {field} must be 0..1000000$"):
        config(**{field: bad})


def test_restarts_from_the_command_line_and_kept_on_resume():
    import argparse

    from btlang.cli import cmd_evolve
    from btlang.cli.evolution_options import KEPT_ON_RESUME

    parser = argparse.ArgumentParser()
    cmd_evolve.add_arguments(parser)
    cfg = cmd_evolve._config(parser.parse_args(["--restart-every", "9", "--restart-quarantine", "3"]))
    assert (cfg.restart_every, cfg.restart_quarantine) == (9, 3)
    assert {"restart_every", "restart_quarantine"} <= set(KEPT_ON_RESUME)


def test_resume_refuses_to_change_restarts(tmp_path, capsys):
    from btlang.cli.main import main

    out = tmp_path / "run"
    out.mkdir()
    (out / "run.sqlite").write_bytes(b"")  # never read: the flag is refused first
    assert main(["evolve", "--resume", str(out), "--restart-every", "3"]) == 2
    assert capsys.readouterr().err == ("btc evolve: error: --resume keeps the run's settings; cannot change "
                                       "--restart-every\n")


def test_btc_island_refuses_restarts_it_could_not_take_in_turn(tmp_path, capsys):
    from btlang.cli.main import main

    code = main(["island", "--bind", "tcp://127.0.0.1:5999", "--restart-every", "5",
                 "--out", str(tmp_path / "i")])
    assert (code, capsys.readouterr().err) == (2, "btc island: error: --restart-every takes turns among one "
                                                  "process's islands; btc island runs one (use btc evolve "
                                                  "--islands N)\n")
    assert not (tmp_path / "i").exists()
