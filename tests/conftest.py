"""Shared fixtures: the built-in parts are built once per test session."""

import pytest

from fpjax.surfaces import curved_surface, dome


@pytest.fixture(scope="session")
def dome_part():
    return dome()


@pytest.fixture(scope="session")
def curved_part():
    return curved_surface()
