"""Shared fixtures: packaged parameters and the Agg backend for figures."""

import matplotlib

matplotlib.use("Agg")

import pytest

from fwemu_drake.params import load_fixed_wing_params, load_multicopter_params


@pytest.fixture(scope="session")
def edge540():
    return load_fixed_wing_params()


@pytest.fixture(scope="session")
def alta_x():
    return load_multicopter_params()
