"""The options declare themselves (usvhunt.options.OptionKind): everything derived from the
declarations agrees with them, so that an option lives in its one module."""

from __future__ import annotations

import dataclasses
import importlib
import math

import numpy as np
import pytest

from usvhunt import options
from usvhunt.engine import OPTIONS, KernelConfig
from usvhunt.scenario import BUILTINS, Scenario, field_unit, get_scenario
from usvhunt.simulation import metrics

KINDS = options.kinds()


def test_the_folder_is_the_registry():
    names = sorted(i.name for i in __import__("pkgutil").iter_modules(options.__path__))
    assert list(KINDS) == names
    assert {"current", "disturbance", "limits", "safety", "sensing"} <= set(KINDS)
    for name, kind in KINDS.items():
        module = importlib.import_module(f"usvhunt.options.{name}")
        assert module.OPTION is kind
        assert OPTIONS[name] == dict(kind.parts)
        assert all(p.kind == name and p.name == key for key, p in kind.parts.items())


def test_env_slices_follow_one_another_in_module_order():
    at = 0
    for name, kind in KINDS.items():
        assert kind.at == at, name
        assert options.ENV[at : at + len(kind.env)] == kind.env
        module = importlib.import_module(f"usvhunt.options.{name}")
        if kind.env:  # the constant its compiled parts read
            assert module.AT == at
        at += len(kind.env)
    assert at == len(options.ENV) == options.N_ENV
    assert len(set(options.ENV)) == len(options.ENV)


def test_scenario_and_kernel_config_have_one_field_per_option_off_by_default():
    scenario_fields = {f.name: f for f in dataclasses.fields(Scenario)}
    config_fields = {f.name: f for f in dataclasses.fields(KernelConfig)}
    sc = get_scenario("paper-constant")
    for name, kind in KINDS.items():
        assert getattr(sc, name) == kind.params()
        assert name in scenario_fields and name in config_fields
        assert getattr(KernelConfig(), name) == kind.off
        assert kind.choose(kind.params()) == kind.off
        assert sc.option_parts()[name] == kind.off
        assert kind.off in KernelConfig().key.split("-")


@pytest.mark.parametrize("name", sorted(BUILTINS))
def test_env_row_is_the_declared_slices(name):
    sc = get_scenario(name)
    row = sc.env_row()
    assert row.shape == (options.N_ENV,)
    for field, kind in KINDS.items():
        want = kind.row(getattr(sc, field), sc)
        np.testing.assert_array_equal(row[kind.at : kind.at + len(kind.env)], want)
    # and the kernel configuration is what the options select
    config = sc.kernel_config()
    assert {k: getattr(config, k) for k in KINDS} == sc.option_parts()


def test_env_row_values_land_where_the_parts_read_them():
    sc = get_scenario("saturated")
    row = sc.env_row()
    assert row[options.ENV.index("tau1_max")] == sc.limits.tau1
    assert row[options.ENV.index("tau3_max")] == sc.limits.tau3
    assert math.isinf(get_scenario("paper-constant").env_row()[options.ENV.index("tau1_max")])


def test_units_come_from_the_declarations():
    for name, kind in KINDS.items():
        for key, unit in kind.units.items():
            assert field_unit(name, key) == unit, (name, key)
        for key in kind.units:
            assert key in {f.name for f in dataclasses.fields(kind.params)}, (name, key)


def test_metric_keys_are_declared_with_units_and_types():
    for kind in KINDS.values():
        for key, (unit, typ) in kind.metric_keys.items():
            assert metrics.METRIC_UNITS[key] == unit
            assert metrics.METRIC_KINDS[key] == typ


def test_kinematic_hunters_refuse_the_dynamic_only_options_by_name():
    from usvhunt.errors import ConfigError
    from usvhunt.options.current import Current
    from usvhunt.options.limits import Limits

    sc = get_scenario("paper-constant")
    with pytest.raises(ConfigError, match=r"drop current/limits or use 'dynamic'"):
        dataclasses.replace(
            sc, hunter_model="kinematic", current=Current(vx=0.1), limits=Limits(tau1=1.0)
        )
    with pytest.raises(ConfigError, match=r"drop limits or use 'dynamic'"):
        dataclasses.replace(sc, hunter_model="kinematic", limits=Limits(tau1=1.0))
