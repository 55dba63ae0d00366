import subprocess

import pytest

from jaas_map.examples import example_episode


def run(command: str, cwd, check: bool = False) -> subprocess.CompletedProcess:
    """Run a shell command line exactly as a user would type it."""
    result = subprocess.run(["bash", "-o", "pipefail", "-c", command], cwd=cwd, capture_output=True, text=True)
    if check and result.returncode != 0:
        raise AssertionError(f"{command!r} failed ({result.returncode}):\n{result.stderr}")
    return result


@pytest.fixture
def mano_episode():
    return example_episode("mano", seed=0, frames=12, image_size=16)
