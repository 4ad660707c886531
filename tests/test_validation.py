import dataclasses
import math

import pytest

import usvhunt
from usvhunt.cli import main
from usvhunt.scenario import scenario_from_dict, scenario_to_dict


def _data():
    return scenario_to_dict(usvhunt.get_scenario("paper-constant"))


@pytest.mark.parametrize(
    "mutate,field",
    [
        (lambda d: d.update(dt=math.nan), "dt"),
        (lambda d: d.update(dt=-0.01), "dt"),
        (lambda d: d.update(t_final=0.0), "t_final"),
        (lambda d: d.update(t_final=1.005, dt=0.01), "t_final"),
        (lambda d: d["hunters"][1].update(l_d=0.0), "hunters[1]"),
        (lambda d: d["hunters"][0].update(l_d=-3.0), "hunters[0]"),
        (lambda d: d.update(hunters=[]), "hunters"),
        (lambda d: d.update(colour="red"), "colour"),
        (lambda d: d["hunters"][2].update(speed=1.0), "hunters[2].speed"),
        (lambda d: d["invader"]["velocity"].update(kind="zigzag"), "invader.velocity"),
        (lambda d: d["invader"]["velocity"].update(vx="fast"), "invader.velocity.vx"),
        (lambda d: d["hunters"][0].update(x=8.0, y=6.0), "hunters[0]"),
        (lambda d: d.update(gains="aggressive"), "gains"),
        (lambda d: d.update(gains={"k": 0.1, "surge": {"kp": -1.0}}), "gains.surge"),
        (lambda d: d["vessel"].update(m11=0.0), "vessel"),
        (lambda d: d["disturbance"].update(u=-1.0), "disturbance"),
        (lambda d: d["autopilot"].update(derivative="both"), "autopilot.derivative"),
        (lambda d: d.update(record_every=0), "record_every"),
        (lambda d: d["hunters"][1].pop("alpha_d"), "alpha_d"),
    ],
)
def test_bad_scenario_is_a_clear_error(mutate, field):
    data = _data()
    mutate(data)
    with pytest.raises(usvhunt.ConfigError) as info:
        scenario_from_dict(data, source="test.toml")
    msg = str(info.value)
    assert "test.toml" in msg and field in msg, msg
    assert "Traceback" not in msg


def test_errors_name_the_bad_value():
    data = _data()
    data["dt"] = -0.5
    with pytest.raises(usvhunt.ConfigError, match=r"dt.*-0\.5"):
        scenario_from_dict(data)


def test_python_api_validates_too():
    with pytest.raises(usvhunt.ConfigError, match="l_d"):
        usvhunt.Hunter(x=0.0, y=0.0, l_d=0.0)
    with pytest.raises(usvhunt.ConfigError, match="hunters"):
        usvhunt.Scenario(hunters=())
    with pytest.raises(usvhunt.ConfigError, match="starts on the invader"):
        usvhunt.Scenario(hunters=(usvhunt.Hunter(x=0.0, y=0.0),))
    with pytest.raises(usvhunt.ConfigError, match="unknown preset"):
        usvhunt.get_scenario("paper-constant").with_gains("fast")


@pytest.mark.parametrize(
    "argv,needle",
    [
        (["run", "no-such-scenario"], "unknown scenario 'no-such-scenario'"),
        (["run", "/nonexistent/dir/s.toml"], "scenario file not found"),
        (["show", "nope"], "unknown scenario"),
    ],
)
def test_cli_reports_bad_input_without_traceback(capsys, argv, needle, tmp_path):
    assert main([*argv[:2], *(["--out", str(tmp_path)] if argv[0] == "run" else [])]) == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err


def test_cli_reports_invalid_file(capsys, tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("bogus = 1\n[[hunters]]\nx = 1.0\ny = 2.0\n")
    assert main(["run", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "bogus: unknown key (value 1)" in err and str(path) in err
    path.write_text("dt = nan\n[[hunters]]\nx = 1.0\ny = 2.0\n")
    assert main(["run", str(path), "--out", str(tmp_path / "o")]) == 2
    assert "dt must be finite, got nan" in capsys.readouterr().err
    path.write_text("dt = [")
    assert main(["run", str(path)]) == 2
    assert "not valid TOML" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_diverging_run_names_time_and_vessel(paper_constant, capsys, tmp_path):
    """dt = 0.025 s puts the paper's stiff yaw pole (−117 1/s) outside RK4's stability region."""
    sc = dataclasses.replace(paper_constant, dt=0.025)
    with pytest.raises(usvhunt.SimulationDiverged) as info:
        usvhunt.simulate(sc)
    err = info.value
    assert isinstance(err.vehicle, int) and 0 <= err.vehicle < 3
    assert 0 < err.time_s < 5
    assert f"hunter {err.vehicle}" in str(err) and "t = " in str(err)
    path = tmp_path / "unstable.toml"
    path.write_text(usvhunt.scenario_to_toml(sc))
    assert main(["run", str(path), "--out", str(tmp_path / "o")]) == 3
    msg = capsys.readouterr().err
    assert "diverged" in msg and "Traceback" not in msg
    assert not (tmp_path / "o" / "metrics.json").exists()
