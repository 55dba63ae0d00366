import pytest

from jaas_map.examples import example_episode


@pytest.fixture
def mano_episode():
    return example_episode("mano", seed=0, frames=12, image_size=16)
