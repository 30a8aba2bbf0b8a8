from pathlib import Path

import numpy as np
import pytest

from aerotow.model import Pose, load_team, paper_team

# the browser fixtures of the replay tests (one chromium per module, a checked page)
pytest_plugins = ["tests.replay_browser"]

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


@pytest.fixture(scope="session")
def team():
    return paper_team()


@pytest.fixture(scope="session")
def square():
    return load_team(EXAMPLES / "square.yaml")


@pytest.fixture(scope="session")
def hexagon():
    return load_team(EXAMPLES / "hexagon.yaml")


@pytest.fixture(scope="session")
def offset_triangle():
    return load_team(EXAMPLES / "triangle-offset.yaml")


@pytest.fixture
def level():
    return Pose.from_euler(np.array([0.0, 0.0, 1.5]), 0.0, 0.0, 0.0)
