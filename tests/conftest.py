"""Shared fixtures: the shipped robots, loaded and derived once per session."""

from pathlib import Path

import pytest

from eectl.model.dynamics import derive
from eectl.model.robot import load_robot

ROOT = Path(__file__).resolve().parent.parent
ROBOTS = sorted((ROOT / "robots").glob("*.toml"))


@pytest.fixture(autouse=True)
def _private_cache(tmp_path, monkeypatch):
    """Every test gets an empty cache of its own."""
    monkeypatch.setenv("EECTL_CACHE_DIR", str(tmp_path / "cache"))


@pytest.fixture(scope="session")
def robot():
    return lambda name: load_robot(ROOT / "robots" / f"{name}.toml")


@pytest.fixture(scope="session")
def dynamics():
    cache = {}

    def get(name, symbolic=False):
        if (name, symbolic) not in cache:
            cache[name, symbolic] = derive(load_robot(ROOT / "robots" / f"{name}.toml"), symbolic)
        return cache[name, symbolic]

    return get
