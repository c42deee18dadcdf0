import pytest

from ..models.conftest import wirings  # noqa: F401  (re-exported fixture)


@pytest.fixture(scope="session")
def wirings_root(wirings):  # noqa: F811
    return wirings
