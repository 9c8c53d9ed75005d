"""Model files (``--model FILE``): loading and validation, applying them to ``SimConfig``,
their effect on a simulation, and how evolution keeps them (runtime.config, docs/runtime.md)."""

import json
import re
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from btlang.cli.main import build_parser, main
from btlang.errors import BtlangError
from btlang.evolution.config import EAConfig
from runtime.config import PROFILES, SimConfig, load_model, validate_model

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

PUSHER = str(EXAMPLES / "pusher.bt")
EXAMPLE = str(EXAMPLES / "model.json")
BIG_FRISBEE = {"arena": {"frisbee_diameter": 0.4}}
TINY = SimConfig(robots=2, seconds=10)  # some of these 8 runs touch the frisbee


def _write(tmp_path, text: str, name: str = "model.json") -> str:
    path = tmp_path / name
    path.write_text(text)
    return str(path)


# --- loading and validation --------------------------------------------------------------
def test_example_model_loads_and_comments_are_ignored():
    model = load_model(EXAMPLE)
    assert set(model) == {"robot", "arena", "controller", "physics"}
    assert model["robot"] == {"ir_range": 0.045}
    assert model["arena"] == {"frisbee_diameter": 0.3}
    assert model["controller"] == {"avoid_threshold": 0.05}
    assert model["physics"] == {"frisbee_friction": 0.8}
    assert "_comment" not in json.dumps(model)


@pytest.mark.parametrize("text, expected", [
    ('{"robots": {}}', "unknown model section 'robots' (choose from robot, arena, controller, physics)"),
    ('{"robot": {"ir_rang": 0.1}}', "unknown field 'ir_rang' in section 'robot' (choose from diameter,"),
    ('{"physics": {"name": "reality"}}', "unknown field 'name' in section 'physics'"),
    ('{"arena": {"frisbee_diameter": "big"}}', 'arena.frisbee_diameter: expected a number, got "big"'),
    ('{"arena": {"frisbee_diameter": true}}', "arena.frisbee_diameter: expected a number, got true"),
    ('{"physics": {"substeps": 2.5}}', "physics.substeps: expected a whole number, got 2.5"),
    ('{"physics": {"substeps": 0}}', "physics.substeps: must be at least 1"),
    ('{"physics": {"latency": 4}}', "physics.latency: must be 0..3 control steps, got 4"),
    ('{"physics": {"camera_latency": -1}}', "physics.camera_latency: must be 0..3 control steps, got -1"),
    ('{"physics": {"contact_friction": -0.1}}', "physics.contact_friction: must be in [0, 5], got -0.1"),
    ('{"physics": {"frisbee_inertia": 0}}', "physics.frisbee_inertia: must be in (0, 1], got 0"),
    ('{"physics": {"frisbee_friction": 7}}', "physics.frisbee_friction: must be in (0, 5], got 7"),
    ('{"physics": {"randomise": 1}}', "physics.randomise: expected true or false, got 1"),
    ('{"physics": {"push_accel": -2}}', "physics.push_accel: must be in [0, 1000], got -2"),
    ('{"robot": {"camera_offset": 0.05}}', "robot.camera_offset: must be in [0, 0.0375], got 0.05"),
    ('{"robot": {"camera_range": -1}}', "robot.camera_range: must be in (0, 1000], got -1"),
    ('{"robot": {"ir_angles": [1, 2]}}', "robot.ir_angles: expected 8 numbers, got 2"),
    ('{"robot": {"camera_third_centres": 5}}', "expected a non-empty list of numbers"),
    ('{"robot": 0.1}', "section 'robot' must be a JSON object"),
    ('[1, 2]', "a model must be a JSON object of sections, got list"),
    ('{"robot": {"ir_range": 0.1,}}', "model file is not valid JSON"),
    ('{"robot": {"diameter": -0.1}}', "robot.diameter: must be in (0, 1], got -0.1"),
    ('{"robot": {"diameter": 1e308}}', "robot.diameter: must be in (0, 1], got 1e+308"),
    ('{"arena": {"half_x": -1}}', "arena.half_x: must be in (0, 100], got -1"),
    ('{"controller": {"v_max": 0}}', "controller.v_max: must be in (0, 10], got 0"),
    ('{"controller": {"v_max": -0.13}}', "controller.v_max: must be in (0, 10], got -0.13"),
    ('{"controller": {"avoid_threshold": 2}}', "controller.avoid_threshold: must be in [0, 1], got 2"),
    ('{"robot": {"ir_angles": [0, 0, 0, 0, 0, 0, 0, 400]}}', "robot.ir_angles: every number must be in "
                                                              "[-180, 180], got 400"),
    ('{"physics": {"substeps": 100000}}', "physics.substeps: must be at most 64, got 100000"),
    ("[" * 100_000 + "]" * 100_000, "model file is not valid JSON"),
])
def test_bad_models_are_clear_errors(tmp_path, text, expected):
    path = _write(tmp_path, text)
    with pytest.raises(BtlangError) as e:
        load_model(path)
    assert expected in str(e.value)
    assert str(e.value).startswith(path)


def test_missing_model_file_is_a_clear_error(tmp_path):
    with pytest.raises(BtlangError, match="cannot read model file"):
        load_model(tmp_path / "absent.json")


def test_ints_are_accepted_for_floats_and_normalised():
    model = validate_model({"arena": {"frisbee_diameter": 1}, "robot": {"ir_angles": list(range(8))}})
    assert model == {"arena": {"frisbee_diameter": 1.0}, "robot": {"ir_angles": [float(i) for i in range(8)]}}
    assert isinstance(model["arena"]["frisbee_diameter"], float)


def test_cli_bad_model_exits_1_without_a_traceback(tmp_path):
    bad = _write(tmp_path, '{"arena": {"frisbee_size": 1}}', "bad.json")
    proc = subprocess.run([sys.executable, "-m", "btlang.cli.main", "sim", PUSHER, "--model", bad],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 1
    assert "Traceback" not in proc.stderr
    assert f"btc sim: error: {bad}: unknown field 'frisbee_size' in section 'arena'" in proc.stderr
    not_json = _write(tmp_path, "robot: {}", "bad2.json")
    for cmd in (["sim", PUSHER], ["compile", PUSHER], ["coverage", PUSHER], ["equiv", PUSHER, PUSHER],
                ["evolve", "--out", str(tmp_path / "run")]):
        assert main([*cmd, "--model", not_json]) == 1, cmd
    assert not (tmp_path / "run").exists()


# --- applying a model ------------------------------------------------------------------
def test_with_model_replaces_fields_and_changes_the_compile_key():
    base = SimConfig(robots=2, seconds=3)
    assert base.with_model(None) is base and base.with_model({}) is base
    cfg = base.with_model(load_model(EXAMPLE))
    assert cfg.robot == replace(base.robot, ir_range=0.045)
    assert cfg.arena.frisbee_diameter == 0.3 and cfg.arena.half_x == base.arena.half_x
    assert cfg.controller.avoid_threshold == 0.05 and cfg.controller.v_max == base.controller.v_max
    assert cfg.physics == replace(PROFILES["fast"], frisbee_friction=0.8)
    assert cfg.compile_key() != base.compile_key()
    # physics overrides apply on top of the chosen profile
    real = SimConfig(profile="reality").with_model({"physics": {"frisbee_friction": 1.0}})
    assert real.physics == replace(PROFILES["reality"], frisbee_friction=1.0)
    # a tuple field from JSON lists
    angles = SimConfig().with_model({"robot": {"ir_angles": [10, 45, 90, 135, -135, -90, -45, -10]}})
    assert angles.robot.ir_angles == (10.0, 45.0, 90.0, 135.0, -135.0, -90.0, -45.0, -10.0)
    with pytest.raises(BtlangError, match="unknown model section"):
        base.with_model({"walls": {}})


def test_compile_writes_the_model_into_the_constants(tmp_path, capsys):
    out = tmp_path / "k.py"
    assert main(["compile", PUSHER, "-o", str(out), "--model", EXAMPLE]) == 0
    src = out.read_text()
    assert "DISC_RADIUS = 0.15\n" in src and "IR_RANGE = 0.045\n" in src
    assert f"model {EXAMPLE}" in src
    assert main(["compile", PUSHER, "-o", str(out)]) == 0
    assert "DISC_RADIUS = 0.11\n" in out.read_text()


# --- the model changes the simulation; no model is today's simulation ----------------------
def test_a_model_changes_the_simulation_and_no_model_does_not():
    from btlang.parser import parse_file
    from runtime import api

    tree = parse_file(PUSHER).root
    today = api.simulate(tree, TINY, sims=8, seed=0).sum_dx
    assert np.any(today != 0)  # the test means something: the frisbee moved in some runs
    np.testing.assert_array_equal(api.simulate(tree, TINY.with_model(None), sims=8, seed=0).sum_dx, today)
    np.testing.assert_array_equal(api.simulate(tree, TINY.with_model({}), sims=8, seed=0).sum_dx, today)
    bigger = api.simulate(tree, TINY.with_model(BIG_FRISBEE), sims=8, seed=0).sum_dx
    assert not np.array_equal(bigger, today)


def test_cli_sim_with_a_model(tmp_path, capsys):
    args = ["sim", PUSHER, "--robots", "2", "--seconds", "10", "--sims", "8", "--json"]
    assert main(args) == 0
    plain = json.loads(capsys.readouterr().out)
    path = _write(tmp_path, json.dumps(dict(BIG_FRISBEE, _comment="bigger frisbee")))
    assert main([*args, "--model", path]) == 0
    modelled = json.loads(capsys.readouterr().out)
    assert plain["model"] is None and modelled["model"] == path
    assert modelled["sum_dx"] != plain["sum_dx"]


# --- evolution keeps the model ----------------------------------------------------------------
def test_eaconfig_model_round_trips_and_defaults_to_empty():
    assert EAConfig().model == {} and "model" in EAConfig().to_dict()
    config = EAConfig(model=load_model(EXAMPLE))
    saved = json.loads(json.dumps(config.to_dict()))  # as the checkpoint and run store keep it
    assert EAConfig.from_dict(saved) == config
    assert EAConfig.from_dict({k: v for k, v in saved.items() if k != "model"}) == EAConfig()  # old runs
    assert hash(config) == hash(EAConfig())  # still hashable; the model is not part of the hash
    assert config.with_overrides(model=None) == config
    with pytest.raises(BtlangError, match="unknown model section"):
        EAConfig(model={"arenas": {}})


def test_evolve_and_island_take_the_model(tmp_path):
    from btlang.cli import cmd_evolve, cmd_island

    parser, _ = build_parser()
    args = parser.parse_args(["evolve", "--model", EXAMPLE])
    assert cmd_evolve._config(args).model == load_model(EXAMPLE)
    assert cmd_evolve._config(parser.parse_args(["evolve"])) == EAConfig.preset("default")
    args = parser.parse_args(["island", "--bind", "tcp://127.0.0.1:0", "--model", EXAMPLE])
    assert cmd_island._config(args, 0).model == load_model(EXAMPLE)
    # --resume keeps the run's model
    assert main(["evolve", "--resume", str(tmp_path), "--model", EXAMPLE]) == 2
    assert main(["island", "--resume", str(tmp_path), "--model", EXAMPLE]) == 2


def test_evaluator_and_real_swarm_simulate_the_model(monkeypatch):
    import runtime.simulator
    from btlang.evolution.evaluator import SimulatorEvaluator
    from btlang.evolution.realswarm import RealSwarm

    built = []

    class Recorder:  # stands in for the Taichi simulator: records the config it was given
        def __init__(self, config, *args, **kwargs):
            built.append(config)

    monkeypatch.setattr(runtime.simulator, "Simulator", Recorder)
    model = load_model(EXAMPLE)
    config = EAConfig(robots=2, seconds=3, model=model)
    SimulatorEvaluator(config, max_sims=4)
    RealSwarm(config)
    evo, real = built
    assert evo == SimConfig(robots=2, seconds=3, profile="fast").with_model(model)
    swarm = SimConfig(robots=2, seconds=config.swap_every, profile="reality", start="left")
    assert real == swarm.with_model(model)
    assert real.physics == replace(PROFILES["reality"], frisbee_friction=0.8)
    built.clear()
    assert SimulatorEvaluator(EAConfig(robots=2, seconds=3), max_sims=4).budget == EAConfig().budget
    assert built == [SimConfig(robots=2, seconds=3, profile="fast")]
    budget = EAConfig(model={"controller": {"memory_budget_nodes": 100}})
    assert SimulatorEvaluator(budget, max_sims=4).budget == 100  # the model's memory budget derates


def test_every_number_of_a_model_has_a_range():
    from runtime.config import _FLOAT_RANGES, MODEL_SECTIONS, model_fields

    numbers = {name for section in MODEL_SECTIONS for name, kind in model_fields(section).items()
               if kind == "float" or kind.startswith("tuple")}
    assert numbers - set(_FLOAT_RANGES) == set()
    # the built-in model and every profile lie inside the ranges (they are what the ranges guard)
    for name in PROFILES:
        SimConfig(profile=name)


@pytest.mark.parametrize("model, expected", [
    ({"robot": {"rab_min": 0.6, "rab_max": 0.5}}, "robot.rab_min (0.6) must be below robot.rab_max (0.5)"),
    ({"robot": {"wheelbase": 0.1}}, "robot.wheelbase (0.1) must not exceed robot.diameter (0.075)"),
    ({"arena": {"half_x": 0.5, "start_left_x": -0.6}}, "arena.start_left_x (-0.6) must lie inside the arena"),
    ({"arena": {"half_y": 0.1, "frisbee_diameter": 0.3}}, "arena.frisbee_diameter (0.3) must fit inside"),
    ({"arena": {"start_left_x": -0.99}}, "arena.start_left_x (-0.99) leaves no room for a robot"),
])
def test_model_numbers_that_contradict_each_other_are_refused(model, expected):
    with pytest.raises(BtlangError, match=re.escape(expected)):
        SimConfig().with_model(model)


_SCALARS = st.one_of(st.none(), st.booleans(), st.integers(-10**6, 10**6), st.floats(), st.text(max_size=5))
_VALUES = st.recursive(
    _SCALARS,
    lambda inner: st.lists(inner, max_size=9) | st.dictionaries(st.text(max_size=5), inner, max_size=3),
    max_leaves=12)


def _field_names():
    from runtime.config import MODEL_SECTIONS, model_fields

    return {section: sorted(model_fields(section)) for section in MODEL_SECTIONS}


@st.composite
def _models(draw):
    """Model-shaped JSON: mostly known sections and fields with any values, sometimes not."""
    names = _field_names()
    model = {}
    for section in draw(st.lists(st.sampled_from([*names, "robots", "_c"]), max_size=4, unique=True)):
        fields_ = names.get(section, ["x"])
        keys = draw(st.lists(st.sampled_from([*fields_, "nope", "_c"]), max_size=4, unique=True))
        model[section] = {k: draw(_VALUES) for k in keys} if draw(st.integers(0, 9)) else draw(_VALUES)
    return model if draw(st.integers(0, 19)) else draw(_VALUES)


@settings(max_examples=400, deadline=None)
@given(model=_models())
def test_any_model_file_is_applied_or_refused_with_a_clear_error(tmp_path_factory, model):
    """Fuzz: whatever JSON a model file holds, loading and applying it either works or is a
    one-line BtlangError naming the file; never another exception, never a config that fails later."""
    path = tmp_path_factory.mktemp("m") / "model.json"
    path.write_text(json.dumps(model))
    try:
        config = SimConfig().with_model(load_model(path))
    except BtlangError as e:
        assert "\n" not in str(e)
        return
    assert config.ticks >= 1 and config.robot.diameter > 0 and config.controller.v_max > 0
    config.physics  # noqa: B018 (the profile with the overrides is whole)


def test_a_run_builds_its_worlds_from_its_own_settings():
    """EAConfig's worlds carry every world setting of the run and only a start differs on request."""
    model = {"arena": {"frisbee_diameter": 0.4}, "physics": {"wheel_noise": 0.2}}
    config = EAConfig(robots=5, seconds=7.5, profile="reality", start="mixed", real_profile="fast",
                      real_start="random", swap_every=30.0, model=model)
    evo = SimConfig(robots=5, seconds=7.5, profile="reality", start="mixed").with_model(model)
    assert config.simulation() == evo and config.simulation() is config.simulation()
    assert config.simulation("left") == replace(evo, start="left")
    assert config.simulation("mixed") is config.simulation()
    assert config.reality() == SimConfig(robots=5, seconds=30.0, profile="fast",
                                         start="random").with_model(model)
    assert config.reality().physics.wheel_noise == 0.2 and config.reality().ticks == 300
    assert EAConfig.from_dict(config.to_dict()).simulation() == evo  # a checkpoint's config rebuilds them
