import pytest

from td_vio_sim import scenario


@pytest.fixture
def short_scenario():
    """A valid scenario dict (defaults filled in) on a real EuRoC trajectory."""
    def make(**sections):
        data = {"name": "test", "trajectory": {"type": "euroc", "sequence": "V1_02_medium",
                                               "start": 10.0, "duration": 2.0}}
        for key, value in sections.items():
            if isinstance(value, dict):
                data.setdefault(key, {}).update(value)
            else:
                data[key] = value
        return scenario.validate(data, "<test>")
    return make
