"""Strict inputs (issue 9): types, unreadable files, overlapping starts, step counts, `show`.

Every case is an input a user can write; each must give one ConfigError naming the field
and the value (files and the Python API alike), never a silent conversion or a traceback.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import os
import re
import subprocess
import sys
import tomllib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from usvhunt.cli import main
from usvhunt.control.autopilot import AutopilotOptions, Gains, ModelGains, PIDGains
from usvhunt.errors import ConfigError
from usvhunt.geometry.ring import assign_slots, even_slots, random_starts
from usvhunt.hulls.paper import VesselParams
from usvhunt.invaders.motion import (
    ConstantVelocity,
    EvasiveMotion,
    FunctionVelocity,
    Invader,
    PIDPair,
    SinusoidalVelocity,
)
from usvhunt.options.current import Current
from usvhunt.options.disturbance import MAX_COMPONENTS, Disturbance
from usvhunt.options.limits import Limits
from usvhunt.options.safety import Safety
from usvhunt.options.sensing import Sensing
from usvhunt.scenario import (
    BUILTINS,
    ENGINE_THROUGHPUT,
    MAX_FILE_BYTES,
    MAX_STEPS,
    Hunter,
    Scenario,
    Settling,
    load_scenario,
    scenario_from_dict,
    scenario_to_dict,
    scenario_to_toml,
)

HUNTERS = (Hunter(x=1.0, y=7.0), Hunter(x=5.0, y=1.0))


def _data(name: str = "paper-constant") -> dict:
    return scenario_to_dict(BUILTINS[name])


def _error(data: dict) -> str:
    with pytest.raises(ConfigError) as info:
        scenario_from_dict(data, source="s.toml")
    msg = str(info.value)
    assert msg.startswith("s.toml: ") and "Traceback" not in msg
    return msg


# --- 1. types in files --------------------------------------------------------------

TOML_HEAD = (
    "dt = 0.01\nt_final = 1.0\n[[hunters]]\nx = 1.0\ny = 2.0\n[[hunters]]\nx = 4.0\ny = 2.0\n"
)


@pytest.mark.parametrize(
    "text,line",
    [
        (
            TOML_HEAD.replace("x = 1.0", "x = false"),
            "hunters[0].x: Input should be a valid number (got False)",
        ),
        (
            TOML_HEAD.replace("dt = 0.01", 'dt = "0.01"'),
            "dt: Input should be a valid number (got '0.01')",
        ),
        (
            'record_every = "3"\n' + TOML_HEAD,
            "record_every: Input should be a valid integer (got '3')",
        ),
        (
            "record_every = 3.0\n" + TOML_HEAD,
            "record_every: Input should be a valid integer (got 3.0)",
        ),
        (
            TOML_HEAD + '[current]\nvx = 0.1\ncompensate = "yes"\n',
            "current.compensate: Input should be a valid boolean (got 'yes')",
        ),
        (
            TOML_HEAD + "[current]\nvx = 0.1\ncompensate = 1\n",
            "current.compensate: Input should be a valid boolean (got 1)",
        ),
        ("name = 5\n" + TOML_HEAD, "name: Input should be a valid string (got 5)"),
        (
            "hunter_model = true\n" + TOML_HEAD,
            "hunter_model: Input should be 'dynamic' or 'kinematic' (got True)",
        ),
        (
            TOML_HEAD + "[disturbance]\nu = 0.1\ncomponents = 2.0\n",
            "disturbance.components: Input should be a valid integer (got 2.0)",
        ),
        (
            TOML_HEAD + "[disturbance]\nu = 0.1\nseed = true\n",
            "disturbance.seed: Input should be a valid integer (got True)",
        ),
        (
            TOML_HEAD + '[sensing]\nkind = "kalman"\nseed = 1.5\n',
            "sensing.seed: Input should be a valid integer (got 1.5)",
        ),
        (
            TOML_HEAD + '[settling]\nhold = "10"\n',
            "settling.hold: Input should be a valid number (got '10')",
        ),
        (
            TOML_HEAD + "[limits]\ntau1 = true\n",
            "limits.tau1: Input should be a valid number (got True)",
        ),
        (
            TOML_HEAD + '[safety]\nradius = "1"\n',
            "safety.radius: Input should be a valid number (got '1')",
        ),
        (
            TOML_HEAD + "[vessel]\nm11 = false\n",
            "vessel.m11: Input should be a valid number (got False)",
        ),
        (
            TOML_HEAD + '[autopilot]\nkind = "lqr"\n',
            "autopilot.kind: Input should be 'pid' or 'model' (got 'lqr')",
        ),
        (
            TOML_HEAD + "[invader]\nheading = false\n",
            "invader.heading: Input should be a valid number (got False)",
        ),
        (
            TOML_HEAD.replace("dt = 0.01", "dt = 2020-01-01"),
            "dt: a date/time is not a valid value here",
        ),
    ],
)
def test_lax_types_in_a_file_are_refused(tmp_path, text, line):
    path = tmp_path / "s.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    msg = str(info.value)
    assert str(path) in msg and line in msg, msg


def test_an_int_where_a_float_belongs_is_a_number(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(
        TOML_HEAD.replace("dt = 0.01", "dt = 1").replace("t_final = 1.0", "t_final = 100")
    )
    sc = load_scenario(path)
    assert sc.dt == 1.0 and type(sc.dt) is float and type(sc.t_final) is float
    assert type(sc.hunters[0].x) is float and sc.n_steps == 100


@pytest.mark.parametrize(
    "mutate,line",
    [
        (
            lambda d: d.update(gains="aggressive"),
            "gains: Input should be 'paper' or 'tuned' (got 'aggressive')",
        ),
        (lambda d: d.update(gains=3), "gains: Input should be 'paper' or 'tuned' (got 3)"),
        (lambda d: d.update(gains=True), "gains: Input should be 'paper' or 'tuned' (got True)"),
        (
            lambda d: d.update(gains={"k": True}),
            "gains.k: Input should be a valid number (got True)",
        ),
        (
            lambda d: d.update(gains={"k": 0.1, "surge": {"kp": "12"}}),
            "gains.surge.kp: Input should be a valid number (got '12')",
        ),
        (
            lambda d: d.update(gains={"k": 0.1, "model": {"zeta": False}}),
            "gains.model.zeta: Input should be a valid number (got False)",
        ),
        (
            lambda d: d["invader"].update(velocity={"kind": "sinusoidal", "ay": "0.5"}),
            "invader.velocity.ay: Input should be a valid number (got '0.5')",
        ),
        (
            lambda d: d["invader"].update(velocity={"kind": "evasive", "strategy": 1}),
            "invader.velocity.strategy: Input should be 'nearest' or 'gap' (got 1)",
        ),
        (
            lambda d: d["invader"].update(
                velocity={"kind": "evasive", "gains": {"surge": {"kp": True}}}
            ),
            "invader.velocity.gains.surge.kp: Input should be a valid number (got True)",
        ),
        (
            lambda d: d["invader"].update(velocity={"kind": "zigzag"}),
            "invader.velocity.kind: unknown kind 'zigzag'; choose one of "
            "('constant', 'sinusoidal', 'evasive', 'cover')",
        ),
        (
            lambda d: d["invader"].update(velocity={"vx": 0.2}),
            "invader.velocity.kind: required key is missing",
        ),
        (
            lambda d: d["invader"].update(velocity={"kind": "function"}),
            "invader.velocity.kind: 'function' needs a Python callable",
        ),
        (
            lambda d: d.update(hunters={"x": 1.0, "y": 2.0}),
            "hunters: Input should be a valid array",
        ),
        (lambda d: d["hunters"].append(3.0), "hunters[3]: Input should be an object (got 3.0)"),
    ],
)
def test_unions_and_nesting_report_the_path_the_user_wrote(mutate, line):
    data = _data()
    mutate(data)
    msg = _error(data)
    assert line in msg, msg
    assert ".table" not in msg and ".preset" not in msg and ".sinusoidal" not in msg


def test_a_valid_gains_table_and_every_velocity_kind_load():
    data = _data()
    data["gains"] = {"k": 1, "surge": {"kp": 12, "ki": 0.7}, "heading": {"kp": 0.1, "kd": 5}}
    sc = scenario_from_dict(data)
    assert sc.gains == Gains(k=0.1 * 10, heading=PIDGains(kp=0.1, kd=5.0)) and sc.gains.k == 1.0
    for name in BUILTINS:
        assert scenario_from_dict(_data(name)) == BUILTINS[name], name


@pytest.mark.parametrize(
    "text,line",
    [
        ("dt = nan\n", "dt must be finite, got nan"),
        ("t_final = inf\n", "t_final must be finite, got inf"),
        ("ring_rate = -inf\n", "ring_rate must be finite, got -inf"),
        ("[invader]\nx = nan\n", "invader.x must be finite, got nan"),
        ("[[hunters]]\nx = inf\ny = 0.0\n", "hunters[0].x must be finite, got inf"),
        ("[limits]\ntau1 = inf\n", "limits.tau1 must be finite, got inf"),
    ],
)
def test_inf_and_nan_from_toml_get_a_clear_message(tmp_path, text, line):
    """TOML has inf and nan; they travel through the JSON step and are refused by name."""
    path = tmp_path / "s.toml"
    base = "" if "[[hunters]]" in text else "[[hunters]]\nx = 1.0\ny = 2.0\n"
    path.write_text(text + base if not text.startswith("[") else base + text)
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    assert line in str(info.value), str(info.value)


def test_numpy_values_in_a_dict_are_numbers():
    """The sweep fills dicts from numpy draws: numpy scalars are numbers, numpy bools bools."""
    data = _data()
    data["hunters"][0]["x"] = np.float64(1.5)
    data["hunters"][1]["y"] = np.int64(2)
    data["record_every"] = np.int32(4)
    sc = scenario_from_dict(data)
    assert (sc.hunters[0].x, sc.hunters[1].y, sc.record_every) == (1.5, 2.0, 4)
    data["hunters"][0]["x"] = np.bool_(True)
    assert "hunters[0].x: Input should be a valid number (got True)" in _error(data)
    data = _data()
    data["dt"] = object()
    assert "dt: expected a number, string, boolean, table or array, got object" in _error(data)


# --- 1b. types in the Python API ----------------------------------------------------


@pytest.mark.parametrize(
    "build,needle",
    [
        (lambda: Hunter(x=True, y=0.0), "x must be a number, got True"),
        (lambda: Hunter(x="1", y=0.0), "x must be a number, got '1'"),
        (lambda: Hunter(x=1.0, y=0.0, alpha_d=False), "alpha_d must be a number, got False"),
        (lambda: Hunter(x=1.0, y=0.0, l_d=np.bool_(True)), "l_d must be a number"),
        (lambda: Current(vx=0.1, compensate="yes"), "compensate must be true or false, got 'yes'"),
        (lambda: Current(vx=0.1, compensate=1), "compensate must be true or false, got 1"),
        (lambda: Limits(tau1=True), "tau1 must be a number, got True"),
        (lambda: Safety(radius="1"), "radius must be a number, got '1'"),
        (lambda: VesselParams(m11=False), "m11 must be a number, got False"),
        (lambda: PIDGains(kp="12"), "kp must be a number, got '12'"),
        (lambda: ModelGains(zeta=True), "zeta must be a number, got True"),
        (lambda: Gains(surge={"kp": 1.0}), "surge must be a PIDGains, got dict"),
        (lambda: Gains(model=PIDGains(kp=1.0)), "model must be a ModelGains, got PIDGains"),
        (lambda: PIDPair(surge=(12.0, 0.7)), "surge must be a PIDGains, got tuple"),
        (lambda: AutopilotOptions(kind="lqr"), "kind must be one of 'pid', 'model', got 'lqr'"),
        (lambda: AutopilotOptions(surge_reference="u"), "surge_reference must be one of"),
        (lambda: AutopilotOptions(derivative="both"), "derivative must be one of"),
        (lambda: Disturbance(u=0.1, seed=1.5), "seed must be an integer >= 0, got 1.5"),
        (lambda: Disturbance(u=0.1, seed=True), "seed must be an integer >= 0, got True"),
        (lambda: Disturbance(u=0.1, seed=-1), "seed must be an integer >= 0, got -1"),
        (
            lambda: Disturbance(u=0.1, components=3.0),
            "components must be an integer in [1, 1000], got 3.0",
        ),
        (
            lambda: Disturbance(u=0.1, components=MAX_COMPONENTS + 1),
            "components must be an integer in [1, 1000]",
        ),
        (lambda: Disturbance(u=0.1, form="square"), "form must be one of 'multisine', 'constant'"),
        (
            lambda: Sensing(kind="gps"),
            "kind must be one of 'truth', 'kalman', 'bearing', got 'gps'",
        ),
        (lambda: Sensing(kind="kalman", seed=2.0), "seed must be an integer >= 0, got 2.0"),
        (lambda: Settling(hold=True), "hold must be a number, got True"),
        (lambda: ConstantVelocity(vx="0.2"), "vx must be a number, got '0.2'"),
        (lambda: ConstantVelocity(kind="sinusoidal"), "kind must be one of 'constant'"),
        (lambda: SinusoidalVelocity(wy=False), "wy must be a number, got False"),
        (lambda: EvasiveMotion(strategy="random"), "strategy must be one of 'nearest', 'gap'"),
        (lambda: EvasiveMotion(gains=Gains()), "gains must be a PIDPair, got Gains"),
        (
            lambda: FunctionVelocity(function=lambda t: (0.0, 0.0), label=3),
            "label must be a string",
        ),
        (lambda: Invader(velocity=(0.2, 0.1)), "velocity must be a ConstantVelocity or"),
        (lambda: Invader(x=False), "x must be a number, got False"),
        (
            lambda: Scenario(hunters=HUNTERS, hunter_model="ideal"),
            "hunter_model must be one of 'dynamic', 'kinematic'",
        ),
        (
            lambda: Scenario(hunters=HUNTERS, slot_assignment="greedy"),
            "slot_assignment must be one of",
        ),
        (
            lambda: Scenario(hunters=HUNTERS, record_every=2.0),
            "record_every must be an integer in [1, 10000], got 2.0",
        ),
        (lambda: Scenario(hunters=HUNTERS, record_every=True), "record_every must be an integer"),
        (lambda: Scenario(hunters=HUNTERS, dt="0.01"), "dt must be a number, got '0.01'"),
        (lambda: Scenario(hunters=HUNTERS, name=None), "name must be a string, got None"),
        (lambda: Scenario(hunters=HUNTERS, gains=3), "gains must be a Gains, got int"),
        (
            lambda: Scenario(hunters=HUNTERS, vessel={"m11": 1.0}),
            "vessel must be a VesselParams or Choice, got dict",
        ),
        (
            lambda: Scenario(hunters=HUNTERS, current=None),
            "current must be a Current, got NoneType",
        ),
        (
            lambda: Scenario(hunters=({"x": 1.0, "y": 2.0},)),
            "hunters[0] must be a Hunter, got dict",
        ),
        (lambda: Scenario(hunters=HUNTERS[0]), "hunters must be a tuple of Hunter, got Hunter"),
        (lambda: Scenario(hunters=5), "hunters must be a tuple of Hunter, got int"),
    ],
)
def test_python_api_rejects_wrong_types(build, needle):
    with pytest.raises(ConfigError) as info:
        build()
    assert needle in str(info.value), str(info.value)


def test_python_api_normalises_numbers_to_plain_python_types():
    h = Hunter(x=1, y=np.float32(2.5), psi=np.int64(0))
    assert (h.x, h.y, h.psi) == (1.0, 2.5, 0.0)
    assert {type(v) for v in (h.x, h.y, h.psi, h.l_d)} == {float}
    sc = Scenario(hunters=[h], dt=1, t_final=10, record_every=np.int64(2))
    assert isinstance(sc.hunters, tuple) and type(sc.dt) is float and type(sc.record_every) is int
    assert Current(vx=0.1, compensate=np.bool_(True)).compensate is True
    assert Disturbance(u=1, seed=np.uint8(3)).seed == 3 and type(Disturbance(u=1).u) is float
    # equal values compare equal whichever numeric type they came in as
    assert Hunter(x=1, y=2) == Hunter(x=1.0, y=2.0)


def test_ring_helpers_validate_their_arguments():
    with pytest.raises(ConfigError, match=r"n must be an integer >= 1, got 2\.0"):
        even_slots(2.0)
    with pytest.raises(ConfigError, match="hunters: at least one hunter is required, got 0"):
        even_slots(0)
    with pytest.raises(ConfigError, match="n must be an integer >= 1, got -3"):
        random_starts(-3, np.random.default_rng(0))
    with pytest.raises(ConfigError, match=r"r_max must be finite, got nan"):
        random_starts(3, np.random.default_rng(0), r_max=math.nan)
    with pytest.raises(ConfigError, match=r"center must be \(x, y\)"):
        random_starts(3, np.random.default_rng(0), center=(0.0, 0.0, 0.0))
    with pytest.raises(ConfigError, match=r"both be \(N, 2\), got \(3, 2\) and \(2, 2\)"):
        assign_slots(np.zeros((3, 2)), np.zeros((2, 2)))
    with pytest.raises(ConfigError, match="n_hunters must be an integer >= 1, got 0"):
        Disturbance(u=0.1).sample(0)


@pytest.mark.parametrize(
    "build,needle",
    [
        (lambda: Hunter(x=1e150, y=0.0), "x must be within ±1e+09 m, got 1e+150"),
        (lambda: Hunter(x=0.0, y=0.0, l_d=1e12), "l_d must be within ±1e+09 m"),
        (lambda: Hunter(x=0.0, y=0.0, u=2e3), "u must be within ±1000 m/s"),
        (lambda: Hunter(x=0.0, y=0.0, psi=1e20), "psi must be within ±1e+06 rad"),
        (lambda: ConstantVelocity(vx=1e200), "vx must be within ±1000 m/s, got 1e+200"),
        (lambda: SinusoidalVelocity(ay=-5e3), "ay must be within ±1000 m/s"),
        (lambda: EvasiveMotion(max_speed=1e4), "max_speed must be within ±1000 m/s"),
        (lambda: Invader(y=-2e9), "y must be within ±1e+09 m"),
        (lambda: Current(vy=1e5), "vy must be within ±1000 m/s"),
        (lambda: Safety(radius=1e10), "radius must be within ±1e+09 m"),
        (
            lambda: Safety(radius=1.0, margin=1e300),
            "margin (1e+300) makes the filter's radius radius·(1 + margin) = 1e+300 m",
        ),
        (lambda: Hunter(x=10**400, y=0.0), "x must be finite"),
    ],
)
def test_absurd_magnitudes_are_input_errors(build, needle):
    with pytest.raises(ConfigError) as info:
        build()
    assert needle in str(info.value), str(info.value)


def test_a_function_invader_beyond_the_speed_limit_is_refused():
    sc = Scenario(
        hunters=HUNTERS,
        t_final=1.0,
        invader=Invader(velocity=FunctionVelocity(function=lambda t: (1e200, 0.0))),
    )
    with pytest.raises(ConfigError, match=r"must return two finite numbers .* within ±1000 m/s"):
        sc.invader.params(sc.dt, sc.n_steps)


# --- 2. unreadable files ------------------------------------------------------------


def _load_message(path) -> str:
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    msg = str(info.value)
    assert "\n" not in msg and str(path) in msg, msg
    return msg


def test_unreadable_scenario_files_are_one_line_errors(tmp_path):
    assert "is a directory" in _load_message(tmp_path)
    latin = tmp_path / "latin1.toml"
    latin.write_bytes('name = "Bjørn"\n'.encode("latin-1"))
    assert "not a UTF-8 text file (byte 0xf8 at offset 10)" in _load_message(latin)
    png = tmp_path / "figure.toml"
    png.write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(range(256)))
    assert "not a UTF-8 text file (byte 0x89 at offset 0)" in _load_message(png)
    nul = tmp_path / "nul.toml"
    nul.write_bytes(b"dt = 0.01\n\x00\x00\x00")
    assert "not valid TOML" in _load_message(nul)
    big = tmp_path / "big.toml"
    with big.open("wb") as f:
        f.truncate(MAX_FILE_BYTES + 1)  # sparse: no 16 MiB written
    assert "larger than 16 MiB" in _load_message(big)
    assert "scenario file not found" in _load_message(tmp_path / "missing.toml")
    deep = tmp_path / "deep.toml"
    deep.write_text("dt = " + "[" * 5000 + "]" * 5000 + "\n")
    assert "nested too deeply" in _load_message(deep)


@pytest.mark.skipif(not os.path.exists("/proc/self/mem"), reason="needs Linux /proc")
def test_a_read_error_is_one_line():
    """Reading /proc/self/mem from offset 0 fails with EIO even for root."""
    assert "cannot read the scenario file: Input/output error" in _load_message("/proc/self/mem")


@pytest.mark.skipif(
    hasattr(os, "geteuid") and os.geteuid() == 0,
    reason="root reads a chmod-000 file anyway; the OSError branch is covered by /proc/self/mem",
)
def test_permission_denied_is_one_line(tmp_path):
    path = tmp_path / "secret.toml"
    path.write_text("dt = 0.01\n")
    path.chmod(0)
    try:
        assert "cannot read the scenario file: Permission denied" in _load_message(path)
    finally:
        path.chmod(0o600)


@pytest.mark.parametrize("target", ["dir", "latin1"])
def test_cli_show_of_an_unreadable_file_exits_2_with_one_line(tmp_path, target):
    path = tmp_path / "x.toml"
    if target == "dir":
        path.mkdir()
    else:
        path.write_bytes(b"x = '\xe9'\n")
    proc = subprocess.run(
        [sys.executable, "-m", "usvhunt", "show", str(path)], capture_output=True, text=True
    )
    assert proc.returncode == 2 and proc.stdout == ""
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("usvhunt: error: ") and str(path) in lines[0]


# --- 3. overlapping starts under a safety filter ------------------------------------


def test_hunters_starting_inside_the_safety_radius_are_an_input_error():
    hunters = (Hunter(x=-6.0, y=1.0), Hunter(x=2.0, y=3.0), Hunter(x=2.3, y=3.4))
    with pytest.raises(ConfigError) as info:
        Scenario(hunters=hunters, safety=Safety(radius=1.0))
    msg = str(info.value)
    assert "hunters[1] and hunters[2] start 0.5 m apart" in msg
    assert "safety radius 1.0 m" in msg
    # the same start without a filter, or with a smaller radius, is fine
    Scenario(hunters=hunters)
    Scenario(hunters=hunters, safety=Safety(radius=0.49))


def test_two_hunters_on_one_spot_with_a_safety_radius_is_refused_in_a_file():
    data = _data("crossing")
    data["hunters"][3].update(x=data["hunters"][2]["x"], y=data["hunters"][2]["y"])
    data["hunters"][1].update(x=-5.2, y=-0.5)  # 1.06 m from hunters[0]: outside 1 m
    msg = _error(data)
    assert "hunters[2] and hunters[3] start 0 m apart, closer than the safety radius 1.0 m" in msg
    assert "more pair" not in msg


def test_the_closest_pair_is_named_and_the_rest_counted():
    hunters = tuple(Hunter(x=float(x), y=5.0) for x in (0.0, 0.8, 1.5, 1.6, 9.0))
    with pytest.raises(ConfigError) as info:
        Scenario(hunters=hunters, safety=Safety(radius=1.0))
    msg = str(info.value)
    # pairs closer than 1 m: (0,1) 0.8, (1,2) 0.7, (2,3) 0.1, (1,3) 0.8
    assert "hunters[2] and hunters[3] start 0.1 m apart" in msg and "(3 more pair(s)" in msg


def test_hunters_exactly_at_the_safety_radius_are_allowed():
    Scenario(hunters=(Hunter(x=0.0, y=5.0), Hunter(x=1.0, y=5.0)), safety=Safety(radius=1.0))
    assert BUILTINS["crossing"].safety.radius == 1.0  # the built-in still loads


# --- 4. step counts -----------------------------------------------------------------


def test_a_billion_step_grid_is_refused_with_the_time_it_would_take():
    with pytest.raises(ConfigError) as info:
        Scenario(hunters=HUNTERS, dt=1e-9, t_final=1e9)
    msg = str(info.value)
    assert "1e+18 steps" in msg and f"{MAX_STEPS:,}" in msg and "MAX_STEPS" in msg
    years = 1e18 * 2 / ENGINE_THROUGHPUT / (365.25 * 86400)
    assert f"about {years:.3g} years" in msg, msg


def test_the_step_limit_is_exact_and_the_estimate_scales_with_hunters():
    Scenario(hunters=HUNTERS, dt=1.0, t_final=float(MAX_STEPS))  # exactly the maximum
    twelve = tuple(Hunter(x=float(i), y=20.0) for i in range(12))
    with pytest.raises(ConfigError) as info:
        Scenario(hunters=twelve, dt=1e-3, t_final=1e6)  # 1e9 steps
    hours = 1e9 * 12 / ENGINE_THROUGHPUT / 3600  # 4800 s: the largest unit that fits
    assert f"12 hunters would need about {hours:.3g} h" in str(info.value)
    with pytest.raises(ConfigError, match=r"more than the maximum"):
        Scenario(hunters=HUNTERS, dt=1.0, t_final=float(MAX_STEPS + 1))


def test_one_duration_format_for_every_message():
    from usvhunt.errors import format_duration

    assert format_duration(59.9) == "59.9 s" and format_duration(60.0) == "1 min"
    assert format_duration(3599.0) == "60 min" and format_duration(3600.0) == "1 h"
    assert format_duration(86400.0 * 2.5) == "2.5 days"
    assert format_duration(365.25 * 86400 * 3.2e4) == "3.2e+04 years"


def test_a_step_ratio_that_overflows_is_a_message_not_an_overflow_error(tmp_path):
    with pytest.raises(ConfigError, match=r"= inf steps, more than the maximum .* need forever"):
        Scenario(hunters=HUNTERS, dt=1e-300, t_final=1e300)
    with pytest.raises(ConfigError, match=r"dt must be > 0"):
        Scenario(hunters=HUNTERS, dt=0.0)
    path = tmp_path / "s.toml"
    path.write_text("dt = 5e-324\nt_final = 1.0\n[[hunters]]\nx = 1.0\ny = 2.0\n")
    assert "steps, more than the maximum" in _load_message_multiline(path)


def _load_message_multiline(path) -> str:
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    return str(info.value)


def test_record_every_and_sensing_period_fit_the_run():
    sc = Scenario(hunters=HUNTERS, t_final=1.0, record_every=100)  # = n_steps: ends only
    assert sc.record_every == sc.n_steps
    with pytest.raises(
        ConfigError, match=r"record_every must be an integer in \[1, 100\], got 101"
    ):
        Scenario(hunters=HUNTERS, t_final=1.0, record_every=101)
    with pytest.raises(ConfigError, match=r"sensing.period \(2.0 s\) is longer than the run"):
        Scenario(hunters=HUNTERS, t_final=1.0, sensing=Sensing(kind="kalman", period=2.0))
    with pytest.raises(ConfigError, match=r"sensing.period \(1e\+300\) is inf steps"):
        Sensing(kind="kalman", period=1e300).every(1e-9)


# --- 5. `usvhunt show`: readable, and it round-trips ---------------------------------

HEADER = re.compile(r"^\[\[?([\w.]+)\]\]?$")


def _tables(text: str) -> list[tuple[str, list[str]]]:
    """(header, key lines) of every table in a TOML text we wrote."""
    out: list[tuple[str, list[str]]] = [("", [])]
    for line in text.splitlines():
        m = HEADER.match(line)
        if m:
            out.append((m.group(1), []))
        elif line and not line.startswith("#"):
            out[-1][1].append(line)
    return out


VARIANTS = [(None, None), ("tuned", None), (None, "model"), ("paper", "model")]


@pytest.mark.parametrize("name", sorted(BUILTINS))
def test_show_round_trips_every_builtin_and_variant(name, tmp_path, capsys):
    for gains, autopilot in VARIANTS:
        argv = ["show", name]
        want = BUILTINS[name]
        if gains:
            argv += ["--gains", gains]
            want = want.with_gains(gains)
        if autopilot:
            argv += ["--autopilot", autopilot]
            want = want.with_autopilot(autopilot)
        assert main(argv) == 0
        text = capsys.readouterr().out
        path = tmp_path / f"{name}-{gains}-{autopilot}.toml"
        path.write_text(text, encoding="utf-8")
        assert load_scenario(path) == want, argv
        assert text == scenario_to_toml(want)
        for header, keys in _tables(text)[1:]:
            assert keys, f"{argv}: empty table [{header}]"


def test_show_is_readable():
    text = scenario_to_toml(BUILTINS["paper-constant"])
    assert "psi = 1.3258176636680326  # 75.96 deg" in text
    assert "alpha_d = -1.0471975511965976  # -60.00 deg" in text
    assert "dt = 0.01  # s" in text
    headers = [h for h, _ in _tables(text)[1:]]
    for off in (
        "law", "current", "limits", "safety", "sensing", "disturbance", "faults", "waves", "wind",
        "obstacles",
    ):  # fmt: skip
        assert off not in headers  # off and at defaults: not written ...
    # (the paper's hunting law at its defaults is left out like the options)
    note = (
        "# Off (defaults, not written): law, current, disturbance, faults, limits, obstacles,"
        " safety, sensing, waves, wind."
    )
    assert note in text
    assert not re.search(r"^[uvr] = 0\.0$", text, re.M)  # ... nor the hunters' rest state
    # every angle comment is the value in degrees
    for value, deg in re.findall(r"= (\S+)  # (-?[\d.]+) deg$", text, re.M):
        assert abs(math.degrees(float(value)) - float(deg)) <= 0.005
    # switched-on parts are written
    assert "[limits]\ntau1 = 2.0  # N\ntau3 = 0.05  # N m" in scenario_to_toml(
        BUILTINS["saturated"]
    )
    assert "[safety]\nradius = 1.0  # m" in scenario_to_toml(BUILTINS["crossing"])


def _round_trip(sc: Scenario) -> Scenario:
    return scenario_from_dict(tomllib.loads(scenario_to_toml(sc)))


def test_show_round_trips_the_awkward_cases():
    base = BUILTINS["paper-constant"]
    cases = [
        # an off part that is not at its defaults must still be written
        dataclasses.replace(base, disturbance=Disturbance(seed=5, components=7)),
        dataclasses.replace(base, current=Current(compensate=True)),
        dataclasses.replace(base, sensing=Sensing(seed=3)),
        dataclasses.replace(base, safety=Safety(gamma=2.0)),
        # custom gains: a full [gains] table with sub-tables
        base.with_gains(Gains(k=0.2, surge=PIDGains(kp=3.0), model=ModelGains(zeta=0.7))),
        # strings that need escaping, and a negative zero
        dataclasses.replace(
            base,
            name='quote " and \\ back',
            description="line one\nline two\ttab \x7f del \u00e9\u4e2d \U0001f6a2",
            hunters=(dataclasses.replace(base.hunters[0], u=-0.0, r=1e-300), *base.hunters[1:]),
        ),
        dataclasses.replace(
            base, hunters=tuple(dataclasses.replace(h, alpha_d=None) for h in base.hunters)
        ),
        dataclasses.replace(
            base,
            invader=Invader(
                x=8.0, y=6.0, heading=-0.0, velocity=SinusoidalVelocity(vx=1e-17, phy=-3.0)
            ),
        ),
    ]
    for sc in cases:
        back = _round_trip(sc)
        assert back == sc
    neg = _round_trip(cases[5]).hunters[0]
    assert math.copysign(1.0, neg.u) == -1.0  # -0.0 is written, not dropped as "at rest"


finite = st.floats(-1e6, 1e6, allow_nan=False, allow_subnormal=True)


@settings(max_examples=60, deadline=None)
@given(
    xs=st.lists(
        st.tuples(finite, finite, st.floats(-7.0, 7.0), st.floats(-5.0, 5.0)),
        min_size=1,
        max_size=5,
    ),
    k=st.floats(1e-6, 1e3),
    dist=st.floats(1e-9, 1e3),
    rate=finite,
)
def test_any_scenario_round_trips_through_show(xs, k, dist, rate):
    hunters = tuple(Hunter(x=x, y=y, psi=p, u=u, l_d=0.5 + abs(u)) for x, y, p, u in xs)
    if any(math.hypot(h.x - 8.0, h.y - 6.0) < 1e-5 for h in hunters):
        return
    sc = Scenario(
        hunters=hunters,
        invader=Invader(x=8.0, y=6.0),
        gains=Gains(k=k),
        settling=Settling(distance=dist),
        ring_rate=rate,
    )
    assert _round_trip(sc) == sc


def test_show_refuses_a_function_invader():
    sc = Scenario(
        hunters=HUNTERS, invader=Invader(velocity=FunctionVelocity(function=lambda t: (0.0, 0.0)))
    )
    with pytest.raises(ConfigError, match="cannot be written to TOML"):
        scenario_to_toml(sc)


def test_scenario_from_dict_does_not_modify_its_input():
    data = _data("evasive")
    before = copy.deepcopy(data)
    scenario_from_dict(data)
    assert data == before


@pytest.mark.parametrize(
    "mutate,line",
    [
        (
            lambda d: d.update(tfinal=3.0),
            "tfinal: unknown key (value 3.0); did you mean 't_final'?",
        ),
        (
            lambda d: d["hunters"][0].update(alpha=1.0),
            "hunters[0].alpha: unknown key (value 1.0); did you mean 'alpha_d'?",
        ),
        (
            lambda d: d.update(current={"compensated": True}),
            "current.compensated: unknown key (value True); did you mean 'compensate'?",
        ),
        (
            lambda d: d.update(gains={"k": 0.1, "surge": {"kp": 1.0, "kii": 1.0}}),
            "gains.surge.kii: unknown key (value 1.0); did you mean 'ki'?",
        ),
        (
            lambda d: d["invader"].update(velocity={"kind": "sinusoidal", "phz": 1.0}),
            "invader.velocity.phz: unknown key (value 1.0); did you mean 'phy'?",
        ),
        (lambda d: d.update(colour="red"), "colour: unknown key (value 'red')\n"),
    ],
)
def test_a_misspelt_key_gets_a_suggestion(mutate, line):
    data = _data()
    mutate(data)
    assert line in _error(data) + "\n"


@pytest.mark.slow
def test_cli_reports_a_lax_type_on_one_line_and_several_on_several(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(TOML_HEAD.replace("x = 1.0", "x = false"))
    cmd = [sys.executable, "-m", "usvhunt", "show", str(path)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr == (
        f"usvhunt: error: {path}: hunters[0].x: Input should be a valid number (got False)\n"
    )
    path.write_text(TOML_HEAD.replace("x = 1.0", "x = false").replace("dt = 0.01", 'dt = "0.01"'))
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert proc.stderr.splitlines() == [
        f"usvhunt: error: {path}: invalid scenario (2 problems)",
        "  dt: Input should be a valid number (got '0.01')",
        "  hunters[0].x: Input should be a valid number (got False)",
    ]


def test_one_pydantic_formatter_for_scenarios_specs_and_manifests():
    from usvhunt.errors import pydantic_problem
    from usvhunt.scenario import get_scenario, scenario_data, scenario_from_dict
    from usvhunt.sweep import spec_from_dict

    long = "x" * 200
    unknown = {"type": "extra_forbidden", "input": long, "msg": "Extra inputs are not permitted"}
    assert pydantic_problem(unknown, "a.b") == f"a.b: unknown key (value {repr(long)[:77]}...)"
    missing = {"type": "missing", "input": {}, "msg": "Field required"}
    assert pydantic_problem(missing, "runs") == "runs: required key is missing"
    shown = {"type": "value_error", "input": 3, "msg": "Value error, must be even, got 3"}
    assert pydantic_problem(shown, "n") == "n: must be even, got 3"
    hidden = {"type": "value_error", "input": 3, "msg": "Value error, must be even"}
    assert pydantic_problem(hidden, "n") == "n: must be even (got 3)"
    typed = {"type": "int_type", "input": "a", "msg": "Input should be a valid integer"}
    assert pydantic_problem(typed, "n") == "n: Input should be a valid integer (got 'a')"
    # the scenario reader and the sweep's spec reader say an unknown key the same way
    data = scenario_data(get_scenario("paper-constant"))
    with pytest.raises(ConfigError) as scenario_error:
        scenario_from_dict({**data, "bogus": 17})
    with pytest.raises(ConfigError) as spec_error:
        spec_from_dict({"base": "paper-constant", "runs": 2, "bogus": 17})
    for info in (scenario_error, spec_error):
        assert "bogus: unknown key (value 17)" in str(info.value), info.value


def test_the_sweeps_choice_is_one_of_and_the_old_name_warns():
    import usvhunt.sweep as sweep
    from usvhunt.parts import Choice

    with pytest.warns(DeprecationWarning, match=r"usvhunt\.sweep\.OneOf"):
        old = sweep.Choice
    assert old is sweep.OneOf and old is not Choice
    assert sweep.OneOf(dist="choice", values=[1, 2]).values == [1, 2]
